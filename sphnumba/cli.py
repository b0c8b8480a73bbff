"""The ``sphnumba`` command line: ``cases``, ``run``, ``bench``, ``validate``."""

from __future__ import annotations

import argparse
import sys
import time


def _cmd_cases(args) -> int:
    from .scene.cases import CASES, DESCRIPTIONS

    width = max(len(k) for k in CASES)
    for name in CASES:
        print(f"{name:<{width}}  {DESCRIPTIONS.get(name, '')}")
    return 0


def _cmd_run(args) -> int:
    from .io.hdf5 import HDF5Writer, check_writable
    from .scene.cases import make_case
    from .simulation import Simulation

    output = args.output or f"{args.case}.h5"
    check_writable(output, args.overwrite)
    scene = make_case(args.case, dx=args.dx)
    sim = Simulation(scene, solver=args.solver, backend=args.backend,
                     neighbours=args.neighbours, dtype=args.dtype, density=args.density)
    writer = HDF5Writer(output, overwrite=args.overwrite)
    sim.add_observer(writer, every_time=args.every)
    print(f"{args.case}: {sim.n_fluid} fluid + {sim.n_wall} wall particles, dx = {scene.dx:g} m, "
          f"{args.solver} on {args.backend} ({args.neighbours}, {sim.describe()['dtype']}), "
          f"c0 = {sim.c0:.3g} m/s -> {output}", file=sys.stderr)
    t0 = time.perf_counter()
    try:
        sim.run(args.t_end, progress=not args.quiet)
    finally:
        writer.close()
    wall = time.perf_counter() - t0
    ups = sim.n_fluid * sim.step_count / max(sim.wall_time, 1e-9)
    print(f"done: {sim.step_count} steps to t = {sim.t:.4g} s in {wall:.1f} s "
          f"({ups / 1e6:.2f} M particle-updates/s), {writer.frames} frames in {output}",
          file=sys.stderr)
    return 0


def _cmd_validate(args) -> int:
    from .validation.command import run_command

    try:
        return run_command(args)
    except ImportError as e:
        print(f"sphnumba: error: {e}", file=sys.stderr)
        return 2


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for tests and docs)."""
    from .neighbours.grid import STRATEGIES
    from .scene.cases import CASES
    from .solvers import SOLVERS

    p = argparse.ArgumentParser(prog="sphnumba", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("cases", help="list the built-in cases").set_defaults(func=_cmd_cases)
    r = sub.add_parser("run", help="run a case and write an HDF5 time series")
    r.add_argument("case", choices=list(CASES))
    r.add_argument("--solver", default="wcsph", choices=list(SOLVERS))
    r.add_argument("--backend", default="cpu", choices=["cpu", "cuda"])
    r.add_argument("--neighbours", default="zsort", choices=list(STRATEGIES))
    r.add_argument("--dx", type=float, default=None, help="particle spacing [m]")
    r.add_argument("--t-end", type=float, default=1.0, help="simulated time [s]")
    r.add_argument("--dtype", default=None, choices=["float32", "float64"],
                   help="default: float64 on cpu, float32 on cuda")
    r.add_argument("--density", default="summation", choices=["summation", "shepard"])
    r.add_argument("--output", default=None, help="HDF5 file (default CASE.h5)")
    r.add_argument("--every", type=float, default=0.02, help="seconds between frames")
    r.add_argument("--overwrite", action="store_true", help="replace an existing output")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)
    sub.add_parser("bench", help="speed tables: sphnumba bench --help")
    from .validation.command import add_arguments as validate_arguments

    v = sub.add_parser("validate", help="run the validation cases and write a report")
    validate_arguments(v)
    v.set_defaults(func=_cmd_validate)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``sphnumba`` console script."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["bench"]:
        from .bench import main as bench_main

        return bench_main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileExistsError, FileNotFoundError, PermissionError, RuntimeError) as e:
        print(f"sphnumba: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
