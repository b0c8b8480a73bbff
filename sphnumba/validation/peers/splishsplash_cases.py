"""SPlisHSPlasH (``pysplishsplash``) as a peer of the validation suite."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os

from .base import Peer

GL_DISPATCH = "/lib/x86_64-linux-gnu/libGLdispatch.so.0"
APT_PACKAGES = "libgl1 libglx0 libopengl0 libglu1-mesa libx11-6"
INSTALL_HINT = (f"pip install pysplishsplash; apt-get install -y {APT_PACKAGES} (its import "
                f"needs LD_PRELOAD={GL_DISPATCH}: see /work/shared/peers/splishsplash.md)")


def _unavailable() -> str | None:
    if importlib.util.find_spec("pysplishsplash") is None:
        return f"pysplishsplash is not installed; {INSTALL_HINT}"
    if not os.path.exists(GL_DISPATCH):
        return f"{GL_DISPATCH} is missing (system OpenGL libraries); {INSTALL_HINT}"
    return None


def _version() -> str | None:
    try:
        return importlib.metadata.version("pysplishsplash")
    except importlib.metadata.PackageNotFoundError:
        return None


SPLISHSPLASH = Peer(name="splishsplash", title="SPlisHSPlasH", install=INSTALL_HINT,
                    unavailable=_unavailable, version=_version, cases={})
