"""What a peer code declares: how to tell whether it is installed, and how it runs each
validation case it can run the same way as sphnumba."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..runner import RunRecord


class PeerError(RuntimeError):
    """A peer that cannot be found or run, or whose output cannot be read."""


@dataclass(frozen=True)
class PeerCase:
    """One validation case as a peer runs it.

    case: the validation case's name; scheme: the peer's solver or scheme (the
    ``solver`` column of its rows); setup: Markdown, the peer's set-up of the case and
    every difference from sphnumba's (kernel, support, walls, viscosity, tank);
    run(resolution, threads, work_dir) -> RunRecord with code = the peer's name, the
    case's own metrics and series, wall time of the steps [s] and simulated time [s]
    (raises on failure: the caller records it); resolutions: mode -> resolutions (the
    case's own when missing); length: the peer's length [m] that resolutions are
    given in (the case's ``length`` when None; resolution = length / dx).
    """

    case: str
    scheme: str
    setup: str
    run: Callable[[float, int, Path], RunRecord]
    resolutions: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    length: float | None = None


@dataclass(frozen=True)
class Peer:
    """A peer code: name (``--peers`` key and the ``code`` column), title, install (how
    to install it), unavailable() -> None when it can run here, else why not (with
    ``install``), version() -> its version or None, cases: case name -> its PeerCases
    (one per scheme),
    not_run: case name -> why the peer does not run that case (reported)."""

    name: str
    title: str
    install: str
    unavailable: Callable[[], str | None]
    version: Callable[[], str | None]
    cases: Mapping[str, tuple[PeerCase, ...]]
    not_run: Mapping[str, str] = field(default_factory=dict)
