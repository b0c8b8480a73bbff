"""Keep ``sphnumba.cuda`` importable next to numba-cuda's import redirector.

numba-cuda installs a meta-path finder (``_numba_cuda_redirector``, loaded from a
.pth file at start-up) that claims every module whose name *contains*
"numba.cuda" and recurses without end on "sphnumba.cuda" (RecursionError on
import). A finder placed ahead of it resolves our own subpackage with the
standard path finder; it touches no other name and imports nothing from numba.
"""

from __future__ import annotations

import importlib.machinery
import sys

PREFIX = "sphnumba.cuda"


class _OwnSubpackageFinder:
    """Resolve ``sphnumba.cuda`` and its submodules with the ordinary PathFinder."""

    @staticmethod
    def find_spec(name, path, target=None):
        if name == PREFIX or name.startswith(PREFIX + "."):
            return importlib.machinery.PathFinder.find_spec(name, path, target)
        return None


def install() -> None:
    """Put the finder first on ``sys.meta_path`` (idempotent)."""
    if not any(isinstance(f, _OwnSubpackageFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _OwnSubpackageFinder())
