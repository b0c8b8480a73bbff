"""Peer codes run beside sphnumba in ``sphnumba validate --peers``: the same case, on
the same machine, in the same run, measured with the case's own metric.

``PEERS`` maps a peer's name to its ``Peer`` (``base.py``); ``run_peers`` runs the
chosen peers on the chosen cases and returns their runs (``RunRecord`` with ``code`` set
to the peer's name) and notes (peers not installed, cases a peer does not run).
"""

from __future__ import annotations

import shutil
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path

from ..case import Case
from ..runner import RunRecord
from .base import Peer, PeerCase, PeerError

__all__ = ["PEERS", "Peer", "PeerCase", "PeerError", "parse_peers", "run_peers"]


def _registry() -> dict[str, Peer]:
    from .pysph_cases import PYSPH
    from .splishsplash_cases import SPLISHSPLASH

    return {p.name: p for p in (PYSPH, SPLISHSPLASH)}


PEERS: dict[str, Peer] = _registry()


def parse_peers(text: str | None, known: dict[str, Peer] | None = None) -> list[str]:
    """Peer names from ``--peers`` text: comma-separated names, ``all``, or ``none`` /
    empty / None (no peers). Raises ValueError naming an unknown peer and the choices."""
    known = PEERS if known is None else known
    if not text or text.strip().lower() == "none":
        return []
    names = [n.strip().lower() for n in text.split(",") if n.strip()]
    if names == ["all"]:
        return list(known)
    bad = [n for n in names if n not in known]
    if bad:
        raise ValueError(f"unknown peer(s) {', '.join(bad)} in --peers; choose from "
                         f"{', '.join(known)}, or all")
    return list(dict.fromkeys(names))


def run_peers(cases: list[Case], mode: str, names: list[str], threads: int,
              peers: dict[str, Peer] | None = None,
              on_run: Callable[[RunRecord], None] | None = None,
              log: Callable[[str], None] | None = None) -> tuple[list[RunRecord], list[dict]]:
    """Run each named peer on each of ``cases`` it can run, at the resolutions of
    ``mode``, on ``threads`` threads, one after the other in temporary folders (removed
    afterwards). Returns (runs, notes); a failed run is a RunRecord with ``error`` set,
    never an exception; notes are dicts (peer, case, status, message, title, version):
    status "ran" (message: the peer's set-up of the case), "not available" (message:
    why, and how to install it) or "not run" (message: why)."""
    peers = PEERS if peers is None else peers
    runs: list[RunRecord] = []
    notes: list[dict] = []
    say = log or (lambda _msg: None)
    for name in names:
        peer = peers[name]
        why = peer.unavailable()
        if why is not None:
            notes.append(dict(peer=name, case="", status="not available", message=why,
                              title=peer.title, version=None))
            say(f"peer {peer.title}: not available ({why})")
            continue
        version = peer.version()
        for case in cases:
            schemes = peer.cases.get(case.name, ())
            if not schemes:
                why = peer.not_run.get(case.name, f"{peer.title} has no set-up of this case")
                notes.append(dict(peer=name, case=case.name, status="not run", message=why,
                                  title=peer.title, version=version))
                continue
            for pc in schemes:
                notes.append(dict(peer=name, case=case.name, status="ran", message=pc.setup,
                                  title=peer.title, version=version))
                for res in pc.resolutions.get(mode, case.resolutions[mode]):
                    rec = _run_one(peer, pc, case, float(res), threads)
                    rec.params.setdefault("version", version)
                    runs.append(rec)
                    say(_summary(peer, case, rec))
                    if on_run:
                        on_run(rec)
    return runs, notes


def _run_one(peer: Peer, pc: PeerCase, case: Case, res: float, threads: int) -> RunRecord:
    work = Path(tempfile.mkdtemp(prefix=f"sphnumba_peer_{peer.name}_"))
    t0 = time.perf_counter()
    try:
        rec = pc.run(res, threads, work)
    except Exception as e:  # noqa: BLE001 - a failed peer run is a result, not a crash
        dx = (pc.length or case.length) / res
        rec = RunRecord(case.name, pc.scheme, "cpu", res, dx, code=peer.name,
                        threads=threads)
        detail = "" if isinstance(e, PeerError) else "\n" + traceback.format_exc(limit=-3)
        rec.error = f"{type(e).__name__}: {e}{detail}"
    finally:
        shutil.rmtree(work, ignore_errors=True)
    rec.elapsed = time.perf_counter() - t0
    return rec


def _summary(peer: Peer, case: Case, r: RunRecord) -> str:
    head = f"peer {peer.title} {case.name} {r.solver} {case.length_name}/dx={r.resolution:g}"
    if r.error is not None:
        return f"{head}: FAILED {r.error.splitlines()[0]}"
    m = case.primary
    return (f"{head}: {r.n_fluid} particles, {r.steps} steps, {r.wall_time:.1f} s; "
            f"{m} = {r.metrics.get(m, float('nan')):.4g}")
