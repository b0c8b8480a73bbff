"""Pressure solvers by name. Adding one is a new module and one entry here."""

from __future__ import annotations

from .base import Solver
from .iisph import IISPH
from .pcisph import PCISPH
from .wcsph import WCSPH

SOLVERS: dict[str, type[Solver]] = {"wcsph": WCSPH, "pcisph": PCISPH, "iisph": IISPH}


def solver_class(name: str) -> type[Solver]:
    """The solver class registered as ``name``."""
    try:
        return SOLVERS[name]
    except KeyError:
        raise ValueError(f"unknown solver {name!r}; choose one of {', '.join(SOLVERS)}") from None


__all__ = ["SOLVERS", "Solver", "solver_class"]
