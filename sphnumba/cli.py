"""The ``sphnumba`` command line: ``cases``, ``run``, ``resume``, ``bench``."""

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
    from .checkpoint import check_checkpoint_paths
    from .io.hdf5 import HDF5Writer, check_writable
    from .run_control import default_checkpoint_path
    from .scene.cases import make_case
    from .simulation import Simulation

    output = args.output or f"{args.case}.h5"
    check_writable(output, args.overwrite)
    ckpt = args.checkpoint or default_checkpoint_path(output)
    check_checkpoint_paths(ckpt, args.overwrite)
    scene = make_case(args.case, dx=args.dx)
    sim = Simulation(scene, solver=args.solver, backend=args.backend,
                     neighbours=args.neighbours, dtype=args.dtype, density=args.density)
    writer = HDF5Writer(output, overwrite=args.overwrite)
    sim.add_observer(writer, every_time=args.every)
    # without --checkpoint-every, a checkpoint is written only on Ctrl-C or a failed step
    sim.enable_checkpoints(ckpt, args.checkpoint_every, overwrite=args.overwrite)
    print(f"{args.case}: {sim.n_fluid} fluid + {sim.n_wall} wall particles, dx = {scene.dx:g} m, "
          f"{args.solver} on {args.backend} ({args.neighbours}, {sim.describe()['dtype']}), "
          f"c0 = {sim.c0:.3g} m/s -> {output}", file=sys.stderr)
    return _run(sim, args.t_end, args.quiet, [writer])


def _run(sim, t_end: float, quiet: bool, writers: list) -> int:
    """Check the disk, run with Ctrl-C and write errors handled, close ``writers``."""
    from .run_control import check_output_room, run_guarded

    check_output_room(sim, t_end, sim.checkpointer)
    t0 = time.perf_counter()
    try:
        run_guarded(sim, t_end, progress=not quiet)
    finally:
        for writer in writers:
            writer.close()
    wall = time.perf_counter() - t0
    ups = sim.n_fluid * sim.step_count / max(sim.wall_time, 1e-9)
    frames = "; ".join(f"{getattr(w, 'frames', '?')} frames in {getattr(w, 'path', w)}"
                       for w in writers)
    ckpt = sim.checkpointer
    saved = (f"; checkpoint {ckpt.path}" if ckpt is not None and ckpt.saved_step == sim.step_count
             else "")
    print(f"done: {sim.step_count} steps to t = {sim.t:.4g} s in {wall:.1f} s "
          f"({ups / 1e6:.2f} M particle-updates/s), {frames or 'no frames'}{saved}",
          file=sys.stderr)
    return 0


def _cmd_resume(args) -> int:
    from .checkpoint import OBSERVER_TYPES, read_checkpoint, restore

    lost = [e["name"] for e in read_checkpoint(args.checkpoint)["observers"]
            if e["type"] not in OBSERVER_TYPES]
    if lost:  # refused before restore touches the outputs
        raise ValueError(f"cannot resume {args.checkpoint} from the command line: its "
                         f"observers {', '.join(lost)} cannot be rebuilt from a checkpoint; "
                         "resume it from a script (Simulation.resume) and add them again")
    sim = restore(args.checkpoint)
    if sim.checkpointer is None:  # a checkpoint written by Simulation.checkpoint
        sim.enable_checkpoints(args.checkpoint, None, overwrite=True)
    t_end = args.t_end if args.t_end is not None else sim.checkpointer.meta.get("t_end")
    if t_end is None:
        raise ValueError(f"{args.checkpoint} does not say until when the run goes; "
                         "give --t-end")
    print(f"resuming {args.checkpoint}: {sim.n_fluid} fluid + {sim.n_wall} wall particles at "
          f"step {sim.step_count}, t = {sim.t:.6g} s, until t = {t_end:g} s", file=sys.stderr)
    writers = [ob.fn for ob in sim._observers if callable(getattr(ob.fn, "close", None))]
    return _run(sim, t_end, args.quiet, writers)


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
    r.add_argument("--overwrite", action="store_true",
                   help="replace an existing output and checkpoint")
    r.add_argument("--checkpoint-every", type=float, default=None, metavar="T",
                   help="write a checkpoint every T simulated seconds (and at the end)")
    r.add_argument("--checkpoint", default=None, metavar="FILE",
                   help="checkpoint file (default OUTPUT.ckpt.h5; also written on Ctrl-C)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)
    c = sub.add_parser("resume", help="continue a run from its checkpoint")
    c.add_argument("checkpoint", help="checkpoint file written by run --checkpoint-every")
    c.add_argument("--t-end", type=float, default=None,
                   help="simulated time to reach [s] (default: the original run's)")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(func=_cmd_resume)
    sub.add_parser("bench", help="speed tables: sphnumba bench --help")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``sphnumba`` console script."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["bench"]:
        from .bench import main as bench_main

        return bench_main(argv[1:])
    args = build_parser().parse_args(argv)
    from .run_control import RunInterrupted

    try:
        return args.func(args)
    except RunInterrupted as e:
        print(f"sphnumba: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("sphnumba: aborted (Ctrl-C); frames and checkpoints written before are kept",
              file=sys.stderr)
        return 130
    except (ValueError, OSError, RuntimeError) as e:
        print(f"sphnumba: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
