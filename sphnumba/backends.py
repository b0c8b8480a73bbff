"""The only module that imports ``sphnumba.cpu`` or ``sphnumba.cuda``.

``sphnumba.cuda`` (and with it numba-cuda) is imported only when a CUDA run is
asked for, so ``import sphnumba`` never probes a GPU driver.
"""

from __future__ import annotations

import importlib
from types import ModuleType

BACKENDS = ("cpu", "cuda")


class BackendUnavailable(RuntimeError):
    """The requested backend cannot run on this machine; the message says what to do."""


def get_backend(name: str) -> ModuleType:
    """Return the backend module for ``name`` ("cpu" | "cuda") or raise a clear error."""
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}")
    if name == "cpu":
        from . import cpu

        return cpu
    try:
        mod = importlib.import_module("sphnumba.cuda")
    except ImportError as e:
        raise BackendUnavailable(
            f"backend='cuda' needs numba-cuda ({e}); install it with "
            "`pip install 'sphnumba[cuda]'`, or use backend='cpu'"
        ) from e
    ok, why = mod.available()
    if not ok:
        raise BackendUnavailable(f"backend='cuda' cannot run here: {why}; use backend='cpu'")
    return mod
