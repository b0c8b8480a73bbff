"""What running SPlisHSPlasH (``pysplishsplash``, C++ + OpenMP) needs: its install check,
the environment its import needs, its scene pieces and its summary counters. Shared by
``benchmarks/peers/splishsplash_dambreak.py`` and ``sphnumba validate --peers``.

The wheel's import crashes unless the system GL dispatcher is preloaded (it bundles its
own copy of libglvnd's dispatcher, which collides with the system libGL its GLU loads):
processes that import it are started with ``LD_PRELOAD`` set (``child_env``).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import re

GL_DISPATCH = "/lib/x86_64-linux-gnu/libGLdispatch.so.0"
APT_PACKAGES = "libgl1 libglx0 libopengl0 libglu1-mesa libx11-6"
INSTALL_HINT = (
    "install it with: pip install pysplishsplash; "
    f"apt-get update && apt-get install -y {APT_PACKAGES}")

#: its ``simulationMethod`` numbers
METHODS = {"wcsph": 0, "pcisph": 1, "iisph": 3, "dfsph": 4}
#: its ``boundaryHandlingMethod`` numbers
BOUNDARIES = {"akinci": 0, "volume-map": 2}

# Unit cube centred at the origin: corners, and triangles as 1-based corner indices in
# counter-clockwise order seen from outside (normals point outwards).
CUBE_VERTICES = [
    (-0.5, -0.5, -0.5), (0.5, -0.5, -0.5), (0.5, 0.5, -0.5), (-0.5, 0.5, -0.5),
    (-0.5, -0.5, 0.5), (0.5, -0.5, 0.5), (0.5, 0.5, 0.5), (-0.5, 0.5, 0.5),
]
CUBE_TRIANGLES = [
    (1, 4, 3), (1, 3, 2),  # z = -0.5
    (5, 6, 7), (5, 7, 8),  # z = +0.5
    (1, 2, 6), (1, 6, 5),  # y = -0.5
    (4, 8, 7), (4, 7, 3),  # y = +0.5
    (1, 5, 8), (1, 8, 4),  # x = -0.5
    (2, 3, 7), (2, 7, 6),  # x = +0.5
]


def configuration(method: str, radius: float, max_dt: float, stiffness: float,
                  boundary: str, sim2d: bool = False) -> dict:
    """The "Configuration" block of a SPlisHSPlasH scene file for our peer runs: particle
    ``radius`` [m], ``method`` (``METHODS``), the 0.1 % density tolerance with 2 to 100
    iterations, CFL method 1 with factor 1 up to ``max_dt`` [s], WCSPH ``stiffness`` [Pa]
    and exponent 7, ``boundary`` handling (``BOUNDARIES``), every export off."""
    conf = {"sim2D": True} if sim2d else {}
    conf.update({
        "particleRadius": radius,
        "density0": 1000,
        "simulationMethod": METHODS[method],
        "gravitation": [0, -9.81, 0],
        "timeStepSize": max_dt,
        "cflMethod": 1,
        "cflFactor": 1,
        "cflMaxTimeStepSize": max_dt,
        "minIterations": 2,
        "maxIterations": 100,
        "maxError": 0.1,  # percent
        "maxIterationsV": 100,
        "maxErrorV": 0.1,
        "enableDivergenceSolver": True,
        "stiffness": stiffness,
        "exponent": 7,
        "boundaryHandlingMethod": BOUNDARIES[boundary],
        "enablePartioExport": False,
        "enableVTKExport": False,
        "enableRigidBodyExport": False,
        "enableRigidBodyVTKExport": False,
        "enableStateExport": False,
    })
    return conf


def unavailable() -> str | None:
    """None when pysplishsplash and the system GL dispatcher are here, else why not and
    how to install them."""
    if importlib.util.find_spec("pysplishsplash") is None:
        return "pysplishsplash is not installed; " + INSTALL_HINT
    if not os.path.exists(GL_DISPATCH):
        return f"{GL_DISPATCH} is missing (system OpenGL libraries); " + INSTALL_HINT
    return None


def version() -> str | None:
    """The installed pysplishsplash version, None if absent."""
    try:
        return importlib.metadata.version("pysplishsplash")
    except importlib.metadata.PackageNotFoundError:
        return None


def child_env(threads: int, base: dict | None = None) -> dict:
    """Environment for a process that imports pysplishsplash: ``OMP_NUM_THREADS`` and the
    GL dispatcher in ``LD_PRELOAD``."""
    env = dict(os.environ if base is None else base, OMP_NUM_THREADS=str(threads))
    preload = env.get("LD_PRELOAD", "")
    if GL_DISPATCH not in preload.split(":"):
        env["LD_PRELOAD"] = ":".join(x for x in (GL_DISPATCH, preload) if x)
    return env


def env_ready(threads: int) -> bool:
    """Whether this process already has ``child_env(threads)``'s settings."""
    return (os.environ.get("OMP_NUM_THREADS") == str(threads)
            and GL_DISPATCH in os.environ.get("LD_PRELOAD", "").split(":"))


def cube_obj_text() -> str:
    """A unit cube centred at the origin as a Wavefront .obj (outward normals)."""
    lines = ["# unit cube centred at the origin, outward normals"]
    lines += [f"v {x} {y} {z}" for x, y, z in CUBE_VERTICES]
    lines += [f"f {a} {b} {c}" for a, b, c in CUBE_TRIANGLES]
    return "\n".join(lines) + "\n"


def parse_summary(text: str) -> dict:
    """Counters from the summaries SPlisHSPlasH prints when its simulator is destroyed.

    Lines look like ``Time sum: SimStep: 32.3 ms``, ``Average time: SimStep: 6.4 ms``,
    ``Total number: Time step size: 0.025`` and ``Average number: DFSPH - iterations: 2``.
    Returns simstep_sum_ms, simstep_avg_ms, dt_sum [s], dt_avg [s], n_fluid, n_boundary,
    iterations (name -> mean per step) and steps (None where absent).
    """

    def last(pattern: str) -> float | None:
        found = re.findall(pattern, text)
        return float(found[-1]) if found else None

    num = r"([-+0-9.eE]+)"
    out: dict = {
        "simstep_sum_ms": last(rf"Time sum: SimStep: {num} ms"),
        "simstep_avg_ms": last(rf"Average time: SimStep: {num} ms"),
        "dt_sum": last(rf"Total number: Time step size: {num}"),
        "dt_avg": last(rf"Average number: Time step size: {num}"),
        "n_fluid": last(r"Number of fluid particles: (\d+)"),
        "n_boundary": last(r"Number of boundary particles: (\d+)"),
        "iterations": {k: float(v) for k, v in
                       re.findall(rf"Average number: \w+ - (iterations\w*): {num}", text)},
    }
    steps = None
    if out["dt_sum"] and out["dt_avg"]:
        steps = round(out["dt_sum"] / out["dt_avg"])
    elif out["simstep_sum_ms"] and out["simstep_avg_ms"]:
        steps = round(out["simstep_sum_ms"] / out["simstep_avg_ms"])
    out["steps"] = steps
    return out
