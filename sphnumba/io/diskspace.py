"""Room to write: free disk space, the process's file-size limit, writable folders.

Checked twice: before a run, for everything the run will write (so that a run that
cannot finish its output fails before any work), and before each frame or checkpoint
(so that a disk that fills up during the run stops it cleanly between two complete
frames instead of failing inside an HDF5 write, which can leave the file unreadable).
"""

from __future__ import annotations

import errno
import os
import resource
import shutil
import tempfile
from pathlib import Path

#: HDF5 metadata of one frame (group, attributes, dataset headers, index growth) [bytes];
#: measured about 3.2 KiB for six datasets, rounded up
FRAME_OVERHEAD = 8 * 1024
#: headroom kept free by every single write [bytes]
MARGIN = 64 * 1024


class DiskSpaceError(OSError):
    """Not enough room for what must be written; raised before writing anything."""


def human(nbytes: float) -> str:
    """``nbytes`` as a short human-readable size (kB, MB, GB: powers of 1000)."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if abs(nbytes) < 1000 or unit == "TB":
            return f"{nbytes:.0f} {unit}" if unit == "B" else f"{nbytes:.1f} {unit}"
        nbytes /= 1000
    return f"{nbytes:.1f} TB"


def folder_of(path: str | os.PathLike) -> Path:
    """The folder a file ``path`` lives (or will live) in."""
    parent = Path(path).parent
    return parent if str(parent) else Path(".")


def probe_writable(folder: str | os.PathLike) -> None:
    """Create and delete a file in ``folder``: catches read-only file systems and
    permissions that ``os.access`` misses (it answers yes to root)."""
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".sphnumba-probe-"):
            pass
    except OSError as e:
        raise PermissionError(f"folder {folder} is not writable ({e.strerror or e}); "
                              "choose another location") from e


def file_size_limit() -> int | None:
    """The process's largest allowed file size [bytes] (``ulimit -f``), None if unlimited."""
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    return None if soft == resource.RLIM_INFINITY else int(soft)


def ensure_room(path: str | os.PathLike, nbytes: int, what: str) -> None:
    """Raise ``DiskSpaceError`` unless ``nbytes`` more [bytes] can be written to ``path``
    (with ``MARGIN`` to spare): free space on its file system and the file-size limit."""
    path = Path(path)
    need = int(nbytes) + MARGIN
    free = shutil.disk_usage(folder_of(path)).free
    if free < need:
        raise DiskSpaceError(errno.ENOSPC,
                             f"not enough disk space to write {what} to {path}: it needs about "
                             f"{human(need)}, {human(free)} are free")
    limit = file_size_limit()
    size = path.stat().st_size if path.exists() else 0
    if limit is not None and size + need > limit:
        raise DiskSpaceError(errno.EFBIG,
                             f"writing {what} would take {path} ({human(size)}) past the "
                             f"file-size limit of {human(limit)} (ulimit -f)")


def check_room(plan: list[tuple[Path, int, str]]) -> None:
    """Before a run: raise ``DiskSpaceError`` unless every (file, bytes, description) of
    ``plan`` fits, summing the files that share a file system."""
    by_device: dict[int, list[tuple[Path, int, str]]] = {}
    for path, nbytes, what in plan:
        by_device.setdefault(os.stat(folder_of(path)).st_dev, []).append((path, nbytes, what))
    limit = file_size_limit()
    for items in by_device.values():
        folder = folder_of(items[0][0])
        free = shutil.disk_usage(folder).free
        need = sum(n for _, n, _ in items) + MARGIN
        if need > free:
            detail = "; ".join(f"{what}: {human(n)}" for _, n, what in items)
            raise DiskSpaceError(errno.ENOSPC,
                                 f"not enough disk space in {folder.resolve()}: the run needs "
                                 f"about {human(need)} ({detail}) but {human(free)} are free; "
                                 "free some space, write fewer frames (--every) or write "
                                 "elsewhere (--output, --checkpoint)")
        for path, nbytes, what in items:
            size = path.stat().st_size if path.exists() else 0
            if limit is not None and size + nbytes > limit:
                raise DiskSpaceError(errno.EFBIG,
                                     f"{what} ({human(size + nbytes)} in {path}) would exceed "
                                     f"the file-size limit of {human(limit)} (ulimit -f)")
