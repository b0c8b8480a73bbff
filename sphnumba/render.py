"""Pictures, movies and an interactive viewer of a results file, drawn with pyvista.

``render`` writes PNG frames (a folder, or one ``.png``) or an ``.mp4`` movie, offscreen,
with no display needed; ``view`` opens a window with a frame slider. Both draw the fluid
particles coloured by a field (``COLOR_FIELDS``) and, optionally, the wall particles in
grey, under a camera and a colour range fixed for the whole run (so a movie neither jumps
nor flickers). The last axis is up: y in 2D (seen face-on), z in 3D (seen from the front
right and above, with the walls between the camera and the fluid cut away).

Offscreen rendering on Linux without a display uses VTK's EGL or OSMesa window; the VTK
wheel loads ``libEGL.so.1`` or ``libOSMesa.so`` from the system at run time, which pip
cannot install (see ``offscreen_support``). Movies need the optional ``imageio`` and
``imageio-ffmpeg`` packages (``pip install 'sphnumba[movie]'``).
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes.util
import functools
import os
import re
import subprocess
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .io.hdf5 import Results, check_writable, load

# name -> (colour-bar title, unit); VTK's own font has no |, rho or square brackets
COLOR_FIELDS: dict[str, tuple[str, str]] = {
    "speed": ("speed", "m/s"),
    "u": ("velocity u, along x", "m/s"),
    "v": ("velocity v, along y", "m/s"),
    "w": ("velocity w, along z", "m/s"),
    "p": ("pressure p", "Pa"),
    "rho": ("density", "kg/m\u00b3"),
}
STYLES = ("spheres", "points")
FRAME_NAME = "frame_{:06d}.png"

_COMPONENTS = {"u": 0, "v": 1, "w": 2}
_CMAPS = {"u": "coolwarm", "v": "coolwarm", "w": "coolwarm"}
_WALL_COLOUR = "#a8a8a8"
_BACKGROUND = "white"
# image fractions: margin on every side, and a strip on the right for the colour bar
_MARGIN = 0.04
_BAR_STRIP = 0.16
# a 3D view from the front (-y), turned towards +x, looking down a little [degrees]
_AZIMUTH_3D = 25.0
_ELEVATION_3D = 22.0
_VIEW_ANGLE_3D = 30.0
# the colour range ignores this fraction of particles at each end, frame by frame, so that
# one pressure spike does not wash out every other colour of the run
_CLIM_TAIL = 0.005


# -- checking what was asked, before any rendering ------------------------------------


def check_color(color: str, dim: int) -> str:
    """Return ``color`` if it names a field of a ``dim``-dimensional run, else raise."""
    names = [c for c in COLOR_FIELDS if c != "w" or dim == 3]
    if color not in names:
        extra = " (w is the z velocity: 3D runs only)" if color == "w" else ""
        raise ValueError(f"unknown colour field {color!r}{extra}; choose one of "
                         f"{', '.join(names)}")
    return color


def parse_frames(text: str | None) -> slice:
    """Parse ``--frames``: ``"a:b"`` (frames a .. b-1, either side may be left out, negative
    counts from the end, as a Python slice) or one index ``"k"``; None means all frames."""
    if text is None or text.strip() in ("", ":"):
        return slice(None)
    parts = text.split(":")
    try:
        if len(parts) == 1:
            k = int(parts[0])
            return slice(k, k + 1 if k != -1 else None)
        if len(parts) == 2:
            a, b = (int(x) if x.strip() else None for x in parts)
            return slice(a, b)
    except ValueError:
        pass
    raise ValueError(f"--frames {text!r} is not a frame range: write a:b (frames a to b-1), "
                     "a:, :b or a single frame index k")


def select_frames(n_frames: int, frames: str | slice | None = None, every: int = 1) -> list[int]:
    """Indices of the frames to draw: the range ``frames`` of ``n_frames``, then every
    ``every``-th of it. Raises if the range reaches outside the file or selects nothing."""
    if not isinstance(every, (int, np.integer)) or every < 1:
        raise ValueError(f"--every must be a whole number >= 1, got {every!r}")
    if n_frames == 0:
        raise ValueError("the results file has no frames yet")
    sl = frames if isinstance(frames, slice) else parse_frames(frames)
    last = n_frames - 1
    for end, top in ((sl.start, last), (sl.stop, n_frames)):
        if end is not None and not -n_frames <= end <= top:
            raise ValueError(f"frame {end} is out of range: the file has {n_frames} frames "
                             f"(0 .. {last}, or -{n_frames} .. -1 from the end)")
    picked = list(range(n_frames))[sl][::every]
    if not picked:
        raise ValueError(f"--frames {sl.start}:{sl.stop} selects no frame of the {n_frames} "
                         f"in the file (0 .. {last})")
    return picked


def _check_size(size: Sequence[int]) -> tuple[int, int]:
    if len(size) != 2 or any(not isinstance(s, (int, np.integer)) or s < 16 for s in size):
        raise ValueError(f"--size needs two whole numbers >= 16 (width height in pixels), "
                         f"got {tuple(size)!r}")
    return int(size[0]), int(size[1])


def _check_style(style: str) -> str:
    if style not in STYLES:
        raise ValueError(f"unknown --style {style!r}; choose one of {', '.join(STYLES)}")
    return style


def _check_clim(clim: Sequence[float] | None) -> tuple[float, float] | None:
    if clim is None:
        return None
    lo, hi = (float(c) for c in clim)
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ValueError(f"--clim LO HI needs finite LO < HI, got {lo:g} {hi:g}")
    return lo, hi


def _output_kind(out: Path) -> str:
    suffix = out.suffix.lower()
    if suffix == ".mp4":
        return "movie"
    if suffix == ".png":
        return "png"
    if suffix == "" or out.is_dir():
        return "folder"
    raise ValueError(f"--out {out}: write a folder (PNG frames), a .png (one frame) or an "
                     ".mp4 (movie)")


def _check_movie_support() -> None:
    try:
        import imageio  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError as e:
        raise RuntimeError(
            f"writing an .mp4 needs the optional packages imageio and imageio-ffmpeg ({e}): "
            "pip install 'sphnumba[movie]' (or pip install imageio imageio-ffmpeg); "
            "without them, write PNG frames with --out FOLDER/") from None


# -- what is drawn ----------------------------------------------------------------------


def color_values(frame: dict[str, np.ndarray], color: str) -> np.ndarray:
    """Per-particle values of the colour field ``color`` in a frame from ``Results.frame``:
    speed and velocity components [m/s], pressure [Pa], density [kg/m^3]."""
    if color == "speed":
        return np.sqrt(np.sum(np.asarray(frame["vel"], dtype=np.float64) ** 2, axis=0))
    if color in _COMPONENTS:
        return np.asarray(frame["vel"][_COMPONENTS[color]], dtype=np.float64)
    return np.asarray(frame[color], dtype=np.float64)


def color_range(results: Results, color: str, frames: Sequence[int]) -> tuple[float, float]:
    """Colour range fixed over ``frames``: from the lowest to the highest per-frame 0.5 /
    99.5 percentile of the field (so that a few outliers do not set it); speed starts at 0
    and velocity components are symmetric about 0. Units those of the field."""
    lows, highs = [], []
    for k in frames:
        vals = color_values(results.frame(k, sort_by_id=False), color)
        if vals.size:
            lo, hi = np.quantile(vals, [_CLIM_TAIL, 1.0 - _CLIM_TAIL])
            lows.append(lo)
            highs.append(hi)
    lo, hi = (min(lows), max(highs)) if lows else (0.0, 1.0)
    if color == "speed":
        lo = 0.0
    elif color in _COMPONENTS:
        hi = max(abs(lo), abs(hi))
        lo = -hi
    if hi - lo <= 1e-12 * max(abs(lo), abs(hi), 1.0):
        pad = 0.01 * abs(hi) if hi else 1.0
        lo, hi = (lo, hi + pad) if color == "speed" else (lo - pad, hi + pad)
    return float(lo), float(hi)


def _points3(pos: np.ndarray) -> np.ndarray:
    """(dim, n) positions -> (n, 3) points, z = 0 in 2D."""
    pos = np.asarray(pos, dtype=np.float64)
    pts = np.zeros((pos.shape[1], 3))
    pts[:, : pos.shape[0]] = pos.T
    return pts


def scene_bounds(results: Results, frames: Sequence[int]) -> np.ndarray:
    """Bounding box [m] of the walls and of the fluid over all of ``frames``, as a (2, 3)
    array (lo, hi; z = 0 in 2D): the box the fixed camera frames."""
    boxes = []
    walls = results.walls.get("pos")
    if walls is not None and walls.shape[1]:
        boxes += [walls.min(axis=1), walls.max(axis=1)]
    for k in frames:
        pos = results.frame(k, sort_by_id=False)["pos"]
        if pos.shape[1]:
            boxes += [pos.min(axis=1), pos.max(axis=1)]
    if not boxes:
        raise ValueError(f"{results.path} holds no particles to draw")
    b = np.array(boxes)
    out = np.zeros((2, 3))
    out[0, : results.dim] = b.min(axis=0)
    out[1, : results.dim] = b.max(axis=0)
    return out


@dataclass(frozen=True)
class Camera:
    """A fixed camera: position, focal point [m], view-up vector; ``parallel`` projection
    with half-height ``parallel_scale`` [m] (2D) or perspective with vertical ``view_angle``
    [degrees] (3D); ``window_center`` shifts the picture left to leave room for the bar."""

    position: tuple[float, float, float]
    focal_point: tuple[float, float, float]
    view_up: tuple[float, float, float]
    parallel: bool
    parallel_scale: float
    view_angle: float
    window_center: tuple[float, float]

    def pixels_per_metre(self, height_px: int) -> float:
        """Image pixels per metre at the focal point."""
        if self.parallel:
            return height_px / (2.0 * self.parallel_scale)
        dist = float(np.linalg.norm(np.subtract(self.position, self.focal_point)))
        return height_px / (2.0 * dist * np.tan(np.radians(self.view_angle) / 2.0))

    def apply(self, plotter) -> None:
        """Set this camera on a pyvista plotter (and keep pyvista from resetting it)."""
        cam = plotter.camera
        cam.position = self.position
        cam.focal_point = self.focal_point
        cam.up = self.view_up
        cam.parallel_projection = self.parallel
        if self.parallel:
            cam.parallel_scale = self.parallel_scale
        else:
            cam.view_angle = self.view_angle
        cam.SetWindowCenter(*self.window_center)
        plotter.camera_set = True


def view_direction_3d() -> np.ndarray:
    """Unit vector from the scene towards the 3D camera (front right, above; z up)."""
    az, el = np.radians(_AZIMUTH_3D), np.radians(_ELEVATION_3D)
    return np.array([np.cos(el) * np.sin(az), -np.cos(el) * np.cos(az), np.sin(el)])


def fixed_camera(bounds: np.ndarray, dim: int, size: tuple[int, int],
                 bottom: float = 0.0) -> Camera:
    """The camera that shows the box ``bounds`` (from ``scene_bounds``) whole in an image of
    ``size`` = (width, height) pixels, left of a strip kept for the colour bar and above a
    strip of ``bottom`` (a fraction of the height) kept free, for a slider."""
    lo, hi = np.asarray(bounds[0], float), np.asarray(bounds[1], float)
    centre = 0.5 * (lo + hi)
    aspect = size[0] / size[1]
    # room left for the box, as half-extents in normalised device coordinates (-1 .. 1)
    half_x = 1.0 - _BAR_STRIP - 2 * _MARGIN
    half_y = 1.0 - 2 * _MARGIN - bottom
    shift = (_BAR_STRIP, -bottom)  # where the box centre lands, negated
    extent = np.maximum(hi - lo, 1e-9)
    if dim == 2:
        scale = max(extent[1] / 2 / half_y, extent[0] / 2 / (aspect * half_x))
        focal = tuple(centre)
        position = (centre[0], centre[1], centre[2] + 10.0 * max(extent[:2]))
        return Camera(position, focal, (0.0, 1.0, 0.0), True, float(scale), 30.0, shift)
    d = view_direction_3d()
    right = np.cross(-d, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, -d)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])]) - centre
    tan_y = np.tan(np.radians(_VIEW_ANGLE_3D) / 2) * half_y
    tan_x = np.tan(np.radians(_VIEW_ANGLE_3D) / 2) * aspect * half_x
    # a corner at depth z towards the camera projects at x / (dist - z): fit every corner
    dist = float(np.max(corners @ d + np.maximum(np.abs(corners @ right) / tan_x,
                                                 np.abs(corners @ up) / tan_y)))
    position = tuple(centre + dist * d)
    return Camera(position, tuple(centre), tuple(up), False, 1.0, _VIEW_ANGLE_3D, shift)


def visible_walls(results: Results, direction: np.ndarray | None = None) -> np.ndarray:
    """(n, 3) wall particle positions [m] to draw. In 3D, the wall particles of each tank
    that lie between the camera (towards ``direction``) and the tank's inside are left out,
    so the fluid stays in sight; in 2D all are drawn."""
    pos = results.walls.get("pos", np.zeros((results.dim, 0)))
    if results.dim == 2 or pos.shape[1] == 0:
        return _points3(pos)
    d = view_direction_3d() if direction is None else np.asarray(direction, float)
    keep = np.ones(pos.shape[1], dtype=bool)
    for tank in results.scene_dict.get("tanks", []):
        lo = np.asarray(tank["lo"], float)[:, None]
        hi = np.asarray(tank["hi"], float)[:, None]
        faces = d[:, None] > 0
        near = np.where(faces, pos > hi, pos < lo)  # beyond the inside, on the camera's side
        far = np.where(faces, pos < lo, pos > hi)
        seen = np.abs(d)[:, None] > 1e-6
        keep &= ~(np.any(near & seen, axis=0) & ~np.any(far, axis=0))
    return _points3(pos[:, keep])


# -- drawing --------------------------------------------------------------------------


def _linux_without_display() -> bool:
    return sys.platform.startswith("linux") and not os.environ.get("DISPLAY")


def _offscreen_window_class() -> str | None:
    """The VTK window class to ask for when rendering offscreen (None: VTK's own choice)."""
    if not _linux_without_display() or os.environ.get("VTK_DEFAULT_OPENGL_WINDOW"):
        return None
    if ctypes.util.find_library("EGL"):
        return "vtkEGLRenderWindow"
    if ctypes.util.find_library("OSMesa"):
        return "vtkOSOpenGLRenderWindow"
    raise RuntimeError(_NO_CONTEXT_HELP.format(why="neither libEGL nor libOSMesa was found"))


_NO_CONTEXT_HELP = (
    "cannot render offscreen: {why}. Without a display, VTK's wheel loads an OpenGL "
    "library from the system at run time, and pip cannot install one. On Debian or Ubuntu: "
    "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri (EGL with Mesa's software "
    "renderer; no GPU needed), or apt-get install libosmesa6 (OSMesa); with a display, "
    "set DISPLAY.")


@contextlib.contextmanager
def _offscreen_env() -> Iterator[None]:
    """Ask VTK for an EGL or OSMesa window while a plotter is made (VTK reads the variable
    when it creates the window), instead of a failing X connection; then restore."""
    cls = _offscreen_window_class()
    if cls is None:
        yield
        return
    os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = cls
    try:
        yield
    finally:
        os.environ.pop("VTK_DEFAULT_OPENGL_WINDOW", None)


_PROBE = """
import numpy as np, pyvista as pv
p = pv.Plotter(off_screen=True, window_size=(48, 32))
p.set_background("white")
a = p.add_mesh(pv.PolyData(np.zeros((1, 3))), style="points_gaussian", color="red",
               render_points_as_spheres=True, emissive=False)
a.mapper.scale_factor = 1.0
img = p.screenshot(return_img=True)
print(type(p.ren_win).__name__)
p.close()
assert img.shape == (32, 48, 3) and (img != 255).any(), "the test picture came out blank"

"""


def _vtk_messages(stderr: str) -> list[str]:
    """The messages of VTK's log lines (no colour codes, time stamps), each once."""
    out: list[str] = []
    for line in re.sub(r"\x1b\[[0-9;]*m", "", stderr).splitlines():
        msg = line.split("| ", 1)[1] if "| " in line else line
        msg = msg.strip()
        if msg and msg not in out:
            out.append(msg)
    return out


@functools.cache
def offscreen_support() -> tuple[bool, str]:
    """Whether this process can render offscreen: (True, VTK window class) or (False, why,
    with what to install). Tried once in a child process, since a missing OpenGL library
    can crash VTK (a segmentation fault) rather than raise."""
    env = dict(os.environ)
    try:
        cls = _offscreen_window_class()
    except RuntimeError as e:
        return False, str(e)
    if cls:
        env["VTK_DEFAULT_OPENGL_WINDOW"] = cls
    try:
        done = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                              text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return False, _NO_CONTEXT_HELP.format(why="a 48 x 32 test render took over 120 s")
    if done.returncode != 0:
        tail = "; ".join(_vtk_messages(done.stderr)[-3:]) or "no message"
        code = (f"signal {-done.returncode}" if done.returncode < 0
                else f"exit status {done.returncode}")
        return False, _NO_CONTEXT_HELP.format(why=f"a test render failed ({code}: {tail})")
    return True, done.stdout.strip().splitlines()[-1]


_FLAT_DISC = (
    "//VTK::Color::Impl\n"
    "if (dot(offsetVCVSOutput.xy, offsetVCVSOutput.xy) > 1.0) { discard; }\n")


def _text_size(height: int) -> int:
    return max(8, round(height / 48))


class FramePainter:
    """One pyvista plotter showing frames of a results file under a fixed camera and colour
    range; ``show(k)`` puts frame ``k`` on it. Built by ``render`` and ``view``.

    frames: the frame indices that the camera and colour range are fixed over; other
    arguments as in ``render``; off_screen: no window; bottom: fraction of the height kept
    free below the scene (for the viewer's slider).
    """

    def __init__(self, results: Results, frames: Sequence[int], *, color: str = "speed",
                 walls: bool = True, clim: Sequence[float] | None = None,
                 size: Sequence[int] = (1280, 720), style: str = "spheres",
                 off_screen: bool = True, bottom: float = 0.0):
        import pyvista as pv

        self.results = results
        self.color = check_color(color, results.dim)
        self.size = _check_size(size)
        self.style = _check_style(style)
        self.frames = list(frames)
        self.clim = _check_clim(clim) or color_range(results, self.color, self.frames)
        self.camera = fixed_camera(scene_bounds(results, self.frames), results.dim, self.size,
                                   bottom)
        self.dx = float(results.scene_dict["dx"])
        self.name = results.scene_dict.get("name") or results.path.stem
        if off_screen:
            with _offscreen_env():
                self.plotter = pv.Plotter(off_screen=True, window_size=list(self.size))
        else:
            self.plotter = pv.Plotter(window_size=list(self.size))
        self.plotter.set_background(_BACKGROUND)
        if walls:
            wall_pts = visible_walls(results)
            if len(wall_pts):
                self._add_particles(pv.PolyData(wall_pts), color=_WALL_COLOUR)
        self._fluid = None
        self.camera.apply(self.plotter)

    def _add_particles(self, poly, **kw):
        if self.style == "spheres":
            actor = self.plotter.add_mesh(poly, style="points_gaussian", emissive=False,
                                          render_points_as_spheres=True, **kw)
            actor.mapper.scale_factor = 0.5 * self.dx  # splat radius [m]
            if self.results.dim == 2:
                # seen face-on, a sphere is a disc: flat, in the colour map's own colours
                actor.mapper.SetSplatShaderCode(_FLAT_DISC)
                actor.prop.lighting = False
        else:
            px = max(1.0, self.dx * self.camera.pixels_per_metre(self.size[1]))
            actor = self.plotter.add_mesh(poly, style="points", point_size=px,
                                          render_points_as_spheres=False, **kw)
        return actor

    def _scalar_bar_args(self) -> dict:
        title, unit = COLOR_FIELDS[self.color]
        fs = _text_size(self.size[1])
        return dict(title=f"{title} ({unit})\n", vertical=True, color="black",
                    position_x=1.0 - 0.7 * _BAR_STRIP, position_y=0.12, width=0.035,
                    height=0.76, title_font_size=fs, label_font_size=fs, n_labels=5,
                    fmt="%.5g", font_family="arial")

    def show(self, k: int) -> None:
        """Put frame ``k`` of the file on the plotter (fluid positions, colours, time)."""
        import pyvista as pv

        frame = self.results.frame(k, sort_by_id=False)
        poly = pv.PolyData(_points3(frame["pos"]))
        poly.point_data[self.color] = color_values(frame, self.color)
        if self._fluid is not None:
            self.plotter.remove_actor(self._fluid, render=False)
        self._fluid = self._add_particles(
            poly, scalars=self.color, clim=self.clim, cmap=_CMAPS.get(self.color, "viridis"),
            scalar_bar_args=self._scalar_bar_args(), name="fluid")
        fs = _text_size(self.size[1])
        corner = (round(_MARGIN * self.size[1]), round((1 - _MARGIN) * self.size[1]) - 2 * fs)
        self.plotter.add_text(f"{self.name}   t = {float(frame['t']):.3f} s", position=corner,
                              font_size=fs, color="black", name="time")

    def screenshot(self, path: Path) -> None:
        """Write the current picture as a PNG of the plotter's size."""
        self.plotter.screenshot(str(path))

    def close(self) -> None:
        """Release the plotter and its window."""
        self.plotter.close()


def _movie_fps(results: Results, frames: Sequence[int], fps: float | None) -> float:
    if fps is not None:
        if not fps > 0:
            raise ValueError(f"--fps must be > 0, got {fps!r}")
        return float(fps)
    if len(frames) < 2:
        return 10.0
    step = float(np.median(np.diff(results.times[list(frames)])))
    return float(np.clip(1.0 / step, 1.0, 60.0)) if step > 0 else 10.0


def render(path: str | os.PathLike, out: str | os.PathLike, *, color: str = "speed",
           walls: bool = True, clim: Sequence[float] | None = None, every: int = 1,
           frames: str | slice | None = None, size: Sequence[int] = (1280, 720),
           style: str = "spheres", fps: float | None = None,
           overwrite: bool = False) -> list[Path]:
    """Draw frames of the results file ``path`` offscreen, without a display.

    out: a folder (one ``frame_NNNNNN.png`` per frame, NNNNNN its index in the file; made
    if missing), a ``.png`` (exactly one frame selected) or an ``.mp4`` movie (needs
    ``pip install 'sphnumba[movie]'``; ``fps`` frames per second, default real time
    within 1 .. 60). color: a name of ``COLOR_FIELDS``; walls: draw wall particles; clim:
    (lo, hi) colour range in the field's unit (default ``color_range`` over the selected
    frames); frames: ``"a:b"`` range of frame indices, then every ``every``-th; size:
    (width, height) [px]; style: "spheres" (radius dx/2) or "points" (flat squares).
    Everything is checked before drawing; existing files are kept unless ``overwrite``.
    Returns the files written.
    """
    results = load(path)
    check_color(color, results.dim)
    size = _check_size(size)
    clim = _check_clim(clim)
    _check_style(style)
    picked = select_frames(len(results), frames, every)
    out = Path(out)
    kind = _output_kind(out)
    if kind == "movie":
        if size[0] % 2 or size[1] % 2:
            raise ValueError(f"an .mp4 needs an even width and height, got --size {size[0]} "
                             f"{size[1]}")
        _check_movie_support()
        check_writable(out, overwrite)
        fps = _movie_fps(results, picked, fps)
        targets = [out]
    elif kind == "png":
        if len(picked) != 1:
            raise ValueError(f"--out {out} is one picture but {len(picked)} frames are "
                             "selected: pick one with --frames k, or give a folder")
        check_writable(out, overwrite)
        targets = [out]
    else:
        if out.exists() and not out.is_dir():
            raise FileExistsError(f"--out {out} is a file, not a folder")
        if not out.exists():
            parent = out.parent if str(out.parent) else Path(".")
            if not parent.is_dir():
                raise FileNotFoundError(f"folder {parent} for the frames folder {out.name} "
                                        "does not exist")
        targets = [out / FRAME_NAME.format(k) for k in picked]
        clash = [t for t in targets if t.exists()]
        if clash and not overwrite:
            raise FileExistsError(f"{len(clash)} frames exist already in {out} (first "
                                  f"{clash[0].name}); choose another --out or pass "
                                  "--overwrite")
    ok, why = offscreen_support()
    if not ok:
        raise RuntimeError(why)

    painter = FramePainter(results, picked, color=color, walls=walls, clim=clim, size=size,
                           style=style, off_screen=True)
    try:
        if kind == "movie":
            painter.plotter.open_movie(str(out), framerate=fps, quality=7, macro_block_size=1)
            for k in picked:
                painter.show(k)
                painter.plotter.write_frame()
        else:
            if kind == "folder":
                out.mkdir(exist_ok=True)
            for k, target in zip(picked, targets, strict=True):
                painter.show(k)
                painter.screenshot(target)
    finally:
        painter.close()
    return targets


def _has_display() -> bool:
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def view(path: str | os.PathLike, *, color: str = "speed", walls: bool = True,
         clim: Sequence[float] | None = None, every: int = 1, frames: str | slice | None = None,
         size: Sequence[int] = (1280, 720), style: str = "spheres") -> None:
    """Open an interactive window on the results file ``path``: a slider picks the frame,
    the mouse turns the camera. Options as in ``render``. Raises RuntimeError when there is
    no display (on Linux: neither DISPLAY nor WAYLAND_DISPLAY set)."""
    results = load(path)
    check_color(color, results.dim)
    picked = select_frames(len(results), frames, every)
    if not _has_display():
        raise RuntimeError("no display to open a window on (neither DISPLAY nor "
                           "WAYLAND_DISPLAY is set); draw pictures without one with "
                           "sphnumba render FILE --out FOLDER/ (or --out movie.mp4)")
    painter = FramePainter(results, picked, color=color, walls=walls, clim=clim, size=size,
                           style=style, off_screen=False, bottom=0.1 if len(picked) > 1 else 0)
    painter.show(picked[0])

    def on_slider(value: float) -> None:
        painter.show(picked[int(round(value))])

    if len(picked) > 1:
        painter.plotter.add_slider_widget(
            on_slider, [0, len(picked) - 1], value=0, title="frame", fmt="%.0f",
            pointa=(0.1, 0.06), pointb=(0.6, 0.06), color="black", style="modern",
            interaction_event="always")
    painter.plotter.show()


# -- command line -----------------------------------------------------------------------


def _common_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="HDF5 results file (sphnumba run ... --output FILE)")
    p.add_argument("--color", "--colour", default="speed", choices=list(COLOR_FIELDS),
                   help="colour field: speed [m/s], velocity u v w [m/s], p [Pa], rho [kg/m^3]")
    p.add_argument("--walls", action=argparse.BooleanOptionalAction, default=True,
                   help="draw the wall particles (default: yes)")
    p.add_argument("--clim", nargs=2, type=float, metavar=("LO", "HI"), default=None,
                   help="colour range in the field's unit (default: fixed from the run)")
    p.add_argument("--every", type=int, default=1, help="draw every k-th selected frame")
    p.add_argument("--frames", default=None, metavar="A:B",
                   help="frame indices A to B-1 (a Python slice; a single K also works; "
                   "negative counts from the end: write --frames=-1)")
    p.add_argument("--size", nargs=2, type=int, default=(1280, 720), metavar=("W", "H"),
                   help="picture size in pixels")
    p.add_argument("--style", default="spheres", choices=list(STYLES),
                   help="particles as shaded spheres of radius dx/2, or flat points")


def _cmd_render(args) -> int:
    written = render(args.file, args.out, color=args.color, walls=args.walls, clim=args.clim,
                     every=args.every, frames=args.frames, size=args.size, style=args.style,
                     fps=args.fps, overwrite=args.overwrite)
    where = written[0] if len(written) == 1 else Path(args.out)
    print(f"wrote {len(written)} file(s): {where}", file=sys.stderr)
    return 0


def _cmd_view(args) -> int:
    view(args.file, color=args.color, walls=args.walls, clim=args.clim, every=args.every,
         frames=args.frames, size=args.size, style=args.style)
    return 0


def add_subcommands(sub) -> None:
    """Add ``render`` and ``view`` to the ``sphnumba`` command's subparsers ``sub``."""
    r = sub.add_parser("render", help="draw frames offscreen: PNG folder, .png or .mp4")
    _common_arguments(r)
    r.add_argument("--out", required=True,
                   help="a folder (PNG per frame), a .png (one frame) or a .mp4 (movie)")
    r.add_argument("--fps", type=float, default=None,
                   help="movie frames per second (default: real time, 1 .. 60)")
    r.add_argument("--overwrite", action="store_true", help="replace existing pictures")
    r.set_defaults(func=_cmd_render)
    v = sub.add_parser("view", help="interactive window with a frame slider (needs a display)")
    _common_arguments(v)
    v.set_defaults(func=_cmd_view)
