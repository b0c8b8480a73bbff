"""A long run that loses nothing: Ctrl-C, failed steps, write errors, disk space.

``run_guarded`` runs a Simulation as ``Simulation.run`` does and adds:

- Ctrl-C (SIGINT) stops after the current step, writes a checkpoint and a last frame
  and raises ``RunInterrupted`` (the command line exits with status 130); a second
  Ctrl-C aborts at once (the last checkpoint stays).
- An error while writing (disk full, file-size limit) stops the run with
  ``OutputError``, whose message says which frames and which checkpoint are kept.
  Frames are written whole and flushed, and checkpoints renamed into place only when
  complete, so everything written before the error stays readable.
- A failed step (NaN, particles leaving the domain) raises ``SimulationError``; with a
  checkpointer attached, the failing state is saved and the message says where.

``check_output_room`` checks before the run that the disk has room for all it writes.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from .checkpoint import Checkpointer, checkpoint_nbytes
from .io.diskspace import check_room, human
from .io.hdf5 import HDF5Writer
from .progress import ProgressBar

EXIT_INTERRUPTED = 130  # the shell's status for a process ended by SIGINT (128 + 2)


class RunInterrupted(RuntimeError):
    """The run was stopped by Ctrl-C after a complete step; the message says what was saved."""

    exit_code = EXIT_INTERRUPTED


class OutputError(RuntimeError):
    """Writing output or a checkpoint failed during the run; the message says what is kept."""


class _Stop(Exception):
    pass


class _StopRequest:
    """SIGINT handler: the first Ctrl-C asks the run to stop after the current step."""

    def __init__(self):
        self.requested = False

    def _handler(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        sys.stderr.write("\nCtrl-C: stopping after this step (press again to abort at once)\n")
        sys.stderr.flush()

    @contextmanager
    def installed(self):
        if (threading.current_thread() is not threading.main_thread()
                or signal.getsignal(signal.SIGINT) is signal.SIG_IGN):
            # handlers can only be set from the main thread; and a shell that starts a
            # background job ignores SIGINT for it, so that Ctrl-C leaves it running
            yield
            return
        old = signal.signal(signal.SIGINT, self._handler)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, old)


def writers_of(sim) -> list[tuple[HDF5Writer, float | None]]:
    """The HDF5 writers observing ``sim`` with their frame interval [s] (None: by steps)."""
    return [(ob.fn, ob.every_time) for ob in sim._observers if isinstance(ob.fn, HDF5Writer)]


def check_output_room(sim, t_end: float, checkpointer: Checkpointer | None = None) -> None:
    """Before the run: raise ``sphnumba.io.diskspace.DiskSpaceError`` unless the disk has
    room for the frames of every HDF5 writer up to ``t_end`` [s] and for the checkpoints
    (the old and the new one coexist while writing, plus a failure file)."""
    plan = []
    for writer, every in writers_of(sim):
        if every is None:
            continue  # frames by step count: their number is not known in advance
        frames = math.floor(max(t_end - sim.t, 0.0) / every + 1e-9) + 2
        per = writer.frame_nbytes(sim)
        fields = [k for k in writer.fields if k in sim.fluid]
        plan.append((writer.path, frames * per,
                     f"output {frames} frames x {sim.n_fluid} particles x {len(fields)} "
                     f"fields, {human(per)} per frame"))
    if checkpointer is not None:
        n = checkpoint_nbytes(sim)
        plan.append((checkpointer.path, 2 * n, f"checkpoints 2 x {human(n)}"))
        plan.append((checkpointer.failure_path, n, f"failure checkpoint {human(n)}"))
    if plan:
        check_room(plan)


def _kept(sim, checkpointer: Checkpointer | None) -> str:
    parts = []
    for writer, _ in writers_of(sim):
        if writer.frames:
            parts.append(f"{writer.frames} frames (t = 0 .. {writer.last_t:.6g} s) are in "
                         f"{writer.path}")
    if checkpointer is not None and checkpointer.saved_t is not None:
        parts.append(f"the last checkpoint is {checkpointer.path} (t = "
                     f"{checkpointer.saved_t:.6g} s, step {checkpointer.saved_step}): continue "
                     f"with `sphnumba resume {checkpointer.path}`")
    else:
        parts.append("no checkpoint was written")
    return "; ".join(parts)


def _interrupted(sim, checkpointer: Checkpointer | None) -> str:
    done = []
    if checkpointer is not None:
        try:
            checkpointer.save(sim)
            done.append(f"checkpoint written to {checkpointer.path}")
        except OSError as e:
            done.append(f"the checkpoint could not be written ({e})")
    # the frame comes after the checkpoint, so a resumed run drops it and writes the
    # frames on their schedule, as an uninterrupted run would
    for writer, _ in writers_of(sim):
        if writer.last_step == sim.step_count:
            continue
        try:
            writer(sim)
            done.append(f"last frame written to {writer.path}")
        except OSError as e:
            done.append(f"the last frame could not be written ({e})")
    msg = (f"interrupted (Ctrl-C) after step {sim.step_count} (t = {sim.t:.6g} s): "
           + "; ".join(done or ["nothing to write"]) + ".")
    if checkpointer is not None and checkpointer.saved_step == sim.step_count:
        msg += f" Continue with: sphnumba resume {checkpointer.path}"
    return msg


def run_guarded(sim, t_end: float, progress: bool | Callable = False,
                final_checkpoint: bool = True):
    """Run ``sim`` to ``t_end`` [s] like ``Simulation.run``, stopping cleanly on Ctrl-C and
    on write errors (see the module docstring); with periodic checkpoints on
    (``sim.checkpointer.every_time``) and ``final_checkpoint``, one more is written at
    the end, so that the run can later be extended. Returns ``sim``."""
    cp = sim.checkpointer
    if cp is not None:
        cp.meta["t_end"] = float(t_end)
    bar = ProgressBar() if progress is True else (progress or None)
    stop = _StopRequest()

    def after_step(s, t_end_):
        if bar is not None:
            bar(s, t_end_)
        if stop.requested:
            raise _Stop

    try:
        with stop.installed():
            try:
                sim.run(t_end, progress=after_step)
            finally:
                if bar is not None and hasattr(bar, "close"):
                    bar.close()
    except _Stop:
        raise RunInterrupted(_interrupted(sim, cp)) from None
    except OSError as e:
        raise OutputError(f"{e}. The run stopped after step {sim.step_count} (t = "
                          f"{sim.t:.6g} s); {_kept(sim, cp)}") from e
    if final_checkpoint and cp is not None and cp.every_time is not None \
            and cp.saved_step != sim.step_count:
        cp.save(sim)
    return sim


def default_checkpoint_path(output: str | Path) -> Path:
    """The checkpoint next to an output: ``run.h5`` (or ``run.pvd``) -> ``run.ckpt.h5``."""
    output = Path(output)
    return output.with_name(output.with_suffix("").name + ".ckpt.h5")
