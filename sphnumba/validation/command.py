"""``sphnumba validate``: run the validation cases, write the report, exit non-zero when
a case falls outside its tolerance.

Exit status: 0 every check passed; 1 a check failed or a run failed; 2 bad arguments
(the command line's error handler).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command's options (used by ``sphnumba.cli``)."""
    p.description = __doc__
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--quick", dest="mode", action="store_const", const="quick",
                      help="coarse resolutions, minutes on 2 CPU cores (the default)")
    mode.add_argument("--full", dest="mode", action="store_const", const="full",
                      help="the real resolutions (run on a GPU)")
    p.set_defaults(mode="quick")
    p.add_argument("--backend", nargs="+", default=["cpu"], choices=["cpu", "cuda"],
                   help="backends to run (default cpu)")
    p.add_argument("--solver", nargs="+", default=None, metavar="NAME",
                   help="solvers to run (default: every registered solver)")
    p.add_argument("--case", nargs="+", default=None, metavar="NAME",
                   help="cases to run (default: all; --list shows them)")
    p.add_argument("--report", default=None, metavar="DIR",
                   help="report folder (new or empty; required unless --list)")
    p.add_argument("--overwrite", action="store_true",
                   help="write into a report folder that is not empty")
    p.add_argument("--no-figures", dest="figures", action="store_false",
                   help="no PNG figures (matplotlib not needed)")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    p.add_argument("--peers", default=None, metavar="LIST",
                   help="also run peer codes on the cases they can run the same way, in "
                        "this run, and put them on the speed-against-error plots: "
                        "comma-separated names (pysph, splishsplash) or all (default: "
                        "none); a peer that is not installed is reported, not an error")
    p.add_argument("--peer-threads", type=int, default=None, metavar="N",
                   help="OpenMP threads of the peers (default: Numba's thread count)")
    p.add_argument("--stability", action="store_true",
                   help="run the stability suite instead (hard cases, CFL and time-step "
                        "sweeps): writes stability.md and stability.csv")
    p.add_argument("--solver-option", action="append", default=None, metavar="KEY=VALUE",
                   help="with --stability: a solver option for every run (JSON value, "
                        "e.g. walls=adami), repeatable; every chosen solver must have it")


def _meta(args, solvers: list[str]) -> dict:
    import numba
    import numpy

    from .. import __version__

    return dict(date=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                host=platform.node(), cpus=os.cpu_count(), python=platform.python_version(),
                numpy=numpy.__version__, numba=numba.__version__, sphnumba=__version__,
                solvers=" ".join(solvers), backends=" ".join(args.backend))


def run_command(args, cases: dict | None = None) -> int:
    """Run the command for parsed ``args``; ``cases`` replaces the registry (tests)."""
    from ..backends import get_backend
    from ..solvers import SOLVERS
    from .registry import all_cases
    from .report import ReportWriter
    from .runner import run_suite

    if getattr(args, "stability", False):
        from .stability_report import run_stability_command

        return run_stability_command(args)
    if getattr(args, "solver_option", None):
        raise ValueError("--solver-option applies to --stability only: the validation "
                         "cases run each solver with the case's own settings")
    registry = cases if cases is not None else all_cases()
    if args.list:
        width = max(len(k) for k in registry)
        for name, c in registry.items():
            print(f"{name:<{width}}  {c.title}")
        return 0
    if not args.report:
        raise ValueError("give the report folder: sphnumba validate --report DIR")
    unknown = [n for n in (args.case or []) if n not in registry]
    if unknown:
        raise ValueError(f"unknown validation case(s) {', '.join(unknown)}; available: "
                         f"{', '.join(registry)}")
    chosen = [registry[n] for n in args.case] if args.case else list(registry.values())
    solvers = args.solver or list(SOLVERS)
    bad = [s for s in solvers if s not in SOLVERS]
    if bad:
        raise ValueError(f"unknown solver(s) {', '.join(bad)}; registered: {', '.join(SOLVERS)}")
    for b in args.backend:
        get_backend(b)  # a clear error now rather than after an hour of CPU runs
    peer_names, peer_threads = _peer_options(args)
    writer = ReportWriter(args.report, overwrite=args.overwrite, figures=args.figures)

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    load_start = os.getloadavg()[0]
    log(f"validate --{args.mode}: {len(chosen)} case(s) x {len(solvers)} solver(s) x "
        f"{len(args.backend)} backend(s) -> {args.report}")
    result = run_suite(chosen, args.mode, solvers, args.backend, on_run=writer.add_run, log=log)
    if peer_names:
        from .peers import run_peers

        result.peer_runs, result.peer_notes = run_peers(
            chosen, args.mode, peer_names, peer_threads, on_run=writer.add_run, log=log)
        result.meta["peers"] = " ".join(peer_names)
        result.meta["peer_threads"] = peer_threads
    result.meta.update(_meta(args, solvers))
    result.meta["elapsed"] = time.perf_counter() - t0
    # other processes on the machine slow every timing in the report: say how busy it was
    result.meta["load_1min_start"] = round(load_start, 2)
    result.meta["load_1min_end"] = round(os.getloadavg()[0], 2)
    path = writer.finish(result)
    checks = result.checks()
    failed = [c for c in checks if c.status == "fail"]
    for c in failed:
        what = "run failed" if c.metric == "run" else (f"{c.metric} = {c.value:.4g} outside "
                                                       f"+-{c.tolerance:.4g}")
        log(f"FAIL {c.case} {c.solver}/{c.backend} at {c.resolution:g}: {what}")
    log(f"validation {'PASSED' if not failed else 'FAILED'}: {len(checks)} checks, "
        f"{len(failed)} failed, {result.meta['elapsed']:.0f} s; report {path}")
    return 0 if not failed else 1


def _peer_options(args) -> tuple[list[str], int]:
    """The peers asked for and their thread count (a ValueError for a bad one)."""
    text = getattr(args, "peers", None)
    if not text:
        return [], 0
    from .peers import parse_peers

    names = parse_peers(text)
    threads = getattr(args, "peer_threads", None)
    if threads is None:
        import numba

        threads = int(numba.get_num_threads())
    if threads < 1:
        raise ValueError(f"--peer-threads must be >= 1, got {threads}")
    return names, threads


def main(argv: list[str] | None = None, cases: dict | None = None) -> int:
    """``sphnumba validate ARGS`` as a function (``cases`` replaces the registry)."""
    p = argparse.ArgumentParser(prog="sphnumba validate", description=__doc__)
    add_arguments(p)
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return run_command(args, cases)
    except (ValueError, FileExistsError, FileNotFoundError, PermissionError, ImportError,
            RuntimeError) as e:
        print(f"sphnumba validate: error: {e}", file=sys.stderr)
        return 2
