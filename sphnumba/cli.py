"""The ``sphnumba`` command line: ``cases``, ``run``, ``resume``, ``export``, ``bench``,
``render``, ``view``, ``validate``."""

from __future__ import annotations

import argparse
import sys
import time


def _cmd_cases(args) -> int:
    from .scene.cases import CASES, DESCRIPTIONS

    if args.write:
        from .scene.cases import make_case
        from .scene.files import RunSettings, save_scene_file

        name, path = args.write
        run = RunSettings(t_end=args.t_end, output=f"{name}.h5")
        save_scene_file(path, make_case(name, dx=args.dx), run, overwrite=args.overwrite)
        print(f"wrote {name} to {path}; edit it and run: sphnumba run {path}", file=sys.stderr)
        return 0
    width = max(len(k) for k in CASES)
    for name in CASES:
        print(f"{name:<{width}}  {DESCRIPTIONS.get(name, '')}")
    return 0


OUTPUT_SUFFIX = {"hdf5": ".h5", "vtk": ".pvd", "pysph": "_output"}


def _writer(fmt: str, output: str, overwrite: bool):
    """The observer writing ``fmt`` ("hdf5" | "vtk" | "pysph") to ``output``."""
    if fmt == "vtk":
        from .io.vtk import VTKWriter

        return VTKWriter(output, overwrite=overwrite)
    if fmt == "pysph":
        from .io.pysph import PySPHWriter

        return PySPHWriter(output, overwrite=overwrite)
    from .io.hdf5 import HDF5Writer

    return HDF5Writer(output, overwrite=overwrite)


def _cmd_run(args) -> int:
    from .checkpoint import check_checkpoint_paths
    from .run_control import default_checkpoint_path
    from .scene.cases import CASES, make_case
    from .scene.files import Limits, RunSettings, check_scene_size, is_scene_file, load_scene_file
    from .simulation import Simulation

    # options given on the command line override a scene file's [run] table
    given = dict(solver=args.solver, backend=args.backend, neighbours=args.neighbours,
                 dtype=args.dtype, density=args.density, t_end=args.t_end)
    given = {k: v for k, v in given.items() if v is not None}
    limits = Limits(max_particles=args.max_particles)
    if is_scene_file(args.case):
        over = {f"run.{k}": v for k, v in given.items()}
        if args.dx is not None:
            over["dx"] = args.dx
        if args.every is not None:
            over["run.output.every"] = args.every
        if args.format is not None:
            over["run.output.format"] = args.format
        sf = load_scene_file(args.case, limits, over)
        scene, run = sf.scene, sf.run
        fmt = run.output_format
        output = args.output or str(sf.output_path())
    elif args.case in CASES:
        scene = make_case(args.case, dx=args.dx)
        fmt = args.format or "hdf5"
        run = RunSettings(**{"t_end": 1.0, **given}).replace(output_every=args.every or 0.02,
                                                             output_format=fmt)
        check_scene_size(scene, run, limits)
        output = args.output or f"{args.case}{OUTPUT_SUFFIX[fmt]}"
    else:
        raise ValueError(f"unknown case {args.case!r}: give a scene file (.toml or .json) or "
                         f"one of {', '.join(CASES)}")
    writer = _writer(fmt, output, args.overwrite)  # checks the output before any work
    ckpt = args.checkpoint or default_checkpoint_path(output)
    check_checkpoint_paths(ckpt, args.overwrite)
    sim = Simulation(scene, **run.simulation_kwargs())
    sim.add_observer(writer, every_time=run.output_every)
    # without --checkpoint-every, a checkpoint is written only on Ctrl-C or a failed step
    sim.enable_checkpoints(ckpt, args.checkpoint_every, overwrite=args.overwrite)
    print(f"{args.case}: {sim.n_fluid} fluid + {sim.n_wall} wall particles, dx = {scene.dx:g} m, "
          f"{run.solver} on {run.backend} ({run.neighbours}, {sim.describe()['dtype']}), "
          f"c0 = {sim.c0:.3g} m/s -> {output}", file=sys.stderr)
    return _run(sim, run.t_end, args.quiet, [writer])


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


def _cmd_export(args) -> int:
    if args.to == "vtk":
        from .io.vtk import export_vtk

        out = export_vtk(args.file, args.out, overwrite=args.overwrite)
    else:
        from .io.pysph import export_pysph

        out = export_pysph(args.file, args.out, overwrite=args.overwrite)
    print(f"{args.file} -> {out}", file=sys.stderr)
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
    from .scene.files import DEFAULT_LIMITS
    from .solvers import SOLVERS

    p = argparse.ArgumentParser(prog="sphnumba", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("cases", help="list the built-in cases, or write one as a scene file")
    c.add_argument("--write", nargs=2, metavar=("NAME", "FILE"),
                   help="write case NAME as an editable scene file FILE (.toml or .json)")
    c.add_argument("--dx", type=float, default=None, help="particle spacing [m] for --write")
    c.add_argument("--t-end", type=float, default=1.0, help="simulated time [s] for --write")
    c.add_argument("--overwrite", action="store_true", help="replace an existing FILE")
    c.set_defaults(func=_cmd_cases)
    r = sub.add_parser("run", help="run a case or a scene file and write an HDF5 time series")
    r.add_argument("case", metavar="CASE_OR_FILE",
                   help=f"a scene file (.toml or .json) or a case: {', '.join(CASES)}")
    # defaults (None) come from the scene file's [run] table, else from Simulation
    r.add_argument("--solver", default=None, choices=list(SOLVERS), help="default wcsph")
    r.add_argument("--backend", default=None, choices=["cpu", "cuda"], help="default cpu")
    r.add_argument("--neighbours", default=None, choices=list(STRATEGIES), help="default zsort")
    r.add_argument("--dx", type=float, default=None, help="particle spacing [m]")
    r.add_argument("--t-end", type=float, default=None, help="simulated time [s] (default 1)")
    r.add_argument("--dtype", default=None, choices=["float32", "float64"],
                   help="default: float64 on cpu, float32 on cuda")
    r.add_argument("--density", default=None, choices=["summation", "shepard"],
                   help="default summation")
    r.add_argument("--format", default=None, choices=list(OUTPUT_SUFFIX),
                   help="hdf5 (ours, default), vtk (.pvd series for ParaView) or pysph "
                        "(a folder in PySPH's layout)")
    r.add_argument("--output", default=None,
                   help="output (default: the scene file's run.output.path, or CASE.h5, "
                        "CASE.pvd or CASE_output by --format)")
    r.add_argument("--every", type=float, default=None,
                   help="seconds between frames (default 0.02)")
    r.add_argument("--max-particles", type=int, default=DEFAULT_LIMITS.max_particles,
                   help="refuse scenes with more particles (default %(default)s)")
    r.add_argument("--overwrite", action="store_true",
                   help="replace an existing output and checkpoint")
    r.add_argument("--checkpoint-every", type=float, default=None, metavar="T",
                   help="write a checkpoint every T simulated seconds (and at the end)")
    r.add_argument("--checkpoint", default=None, metavar="FILE",
                   help="checkpoint file (default OUTPUT.ckpt.h5; also written on Ctrl-C)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)
    rs = sub.add_parser("resume", help="continue a run from its checkpoint")
    rs.add_argument("checkpoint", help="checkpoint file written by run --checkpoint-every")
    rs.add_argument("--t-end", type=float, default=None,
                    help="simulated time to reach [s] (default: the original run's)")
    rs.add_argument("--quiet", action="store_true", help="no progress bar")
    rs.set_defaults(func=_cmd_resume)
    e = sub.add_parser("export", help="convert a sphnumba HDF5 file to VTK or PySPH's layout")
    e.add_argument("file", help="sphnumba HDF5 results file")
    e.add_argument("--to", required=True, choices=["vtk", "pysph"],
                   help="vtk: .pvd series for ParaView; pysph: a folder in PySPH's layout")
    e.add_argument("--out", default=None,
                   help="output (default: FILE's stem + .pvd, or + _output for pysph)")
    e.add_argument("--overwrite", action="store_true", help="replace an existing output")
    e.set_defaults(func=_cmd_export)
    sub.add_parser("bench", help="speed tables: sphnumba bench --help")
    from .render import add_subcommands

    add_subcommands(sub)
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
