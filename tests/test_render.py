"""Pictures of results files: offscreen PNG frames and movies, their camera, colours and the
errors for bad requests.

The pictures are checked against the camera's own projection: the pixel under every particle
centre must show that particle (a colour of the map for fluid, grey for walls, white where
walls are switched off), and in 2D, where discs are drawn flat, its colour must be the colour
map's at the particle's value.
"""

import sys

import numpy as np
import pytest
from matplotlib import colormaps
from PIL import Image

import sphnumba as s
from sphnumba import render as rd
from sphnumba.cli import main

SIZE_2D = (960, 540)
SIZE_3D = (480, 360)


def _run(path, case, dx, t_end, every):
    sim = s.Simulation(s.make_case(case, dx=dx))
    w = s.HDF5Writer(path)
    sim.add_observer(w, every_time=every)
    sim.run(t_end)
    w.close()
    return path


@pytest.fixture(scope="module")
def run2d(tmp_path_factory):
    """dam-break-2d at dx = 5 cm: 200 fluid particles, frames at t = 0, 0.1, 0.2 s."""
    return _run(tmp_path_factory.mktemp("r2") / "db2.h5", "dam-break-2d", 0.05, 0.2, 0.1)


@pytest.fixture(scope="module")
def run3d(tmp_path_factory):
    """dam-break-3d at dx = 10 cm: 250 fluid particles, frames at t = 0, 0.05, 0.1 s."""
    return _run(tmp_path_factory.mktemp("r3") / "db3.h5", "dam-break-3d", 0.1, 0.1, 0.05)


@pytest.fixture(scope="module")
def offscreen():
    ok, why = rd.offscreen_support()
    if not ok:
        pytest.skip(why)


def _img(path):
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def _chromatic(img):
    """Pixels of a colour-map colour: walls are grey, text black, background white."""
    return img.max(axis=-1) - img.min(axis=-1) > 20


def _project(cam, pts, size):
    """Pixel (column, row from the top) of points (n, 3) under camera ``cam``."""
    w, h = size
    aspect = w / h
    wx, wy = cam.window_center
    if cam.parallel:
        ndc_x = (pts[:, 0] - cam.focal_point[0]) / (cam.parallel_scale * aspect) - wx
        ndc_y = (pts[:, 1] - cam.focal_point[1]) / cam.parallel_scale - wy
    else:
        pos = np.array(cam.position)
        f = np.array(cam.focal_point) - pos
        f /= np.linalg.norm(f)
        r = np.cross(f, cam.view_up)
        r /= np.linalg.norm(r)
        u = np.cross(r, f)
        rel = pts - pos
        t = np.tan(np.radians(cam.view_angle) / 2)
        depth = rel @ f
        ndc_x = (rel @ r) / (depth * t * aspect) - wx
        ndc_y = (rel @ u) / (depth * t) - wy
    col = np.floor((ndc_x + 1) / 2 * w).astype(int)
    row = np.floor((1 - ndc_y) / 2 * h).astype(int)
    return col, row


def _camera(path, frames, size):
    r = s.load(path)
    return r, rd.fixed_camera(rd.scene_bounds(r, frames), r.dim, size)


@pytest.fixture(scope="module")
def speed2d(run2d, offscreen, tmp_path_factory):
    out = tmp_path_factory.mktemp("speed2d") / "frames"
    return rd.render(run2d, out, color="speed", size=SIZE_2D)


@pytest.fixture(scope="module")
def pressure2d(run2d, offscreen, tmp_path_factory):
    out = tmp_path_factory.mktemp("p2d") / "frames"
    return rd.render(run2d, out, color="p", size=SIZE_2D)


# -- frames, selection, sizes --------------------------------------------------------------


def test_select_frames():
    assert rd.select_frames(5) == [0, 1, 2, 3, 4]
    assert rd.select_frames(5, "1:4") == [1, 2, 3]
    assert rd.select_frames(5, "-2:") == [3, 4]
    assert rd.select_frames(5, "-1") == [4] and rd.select_frames(5, "2") == [2]
    assert rd.select_frames(5, ":", every=2) == [0, 2, 4]
    assert rd.select_frames(5, "1:", every=3) == [1, 4]


def test_2d_frames_are_written_at_the_requested_size(speed2d, run2d):
    assert [p.name for p in speed2d] == ["frame_000000.png", "frame_000001.png",
                                         "frame_000002.png"]
    for p in speed2d:
        assert Image.open(p).size == SIZE_2D


def test_2d_particles_are_where_the_camera_puts_them(speed2d, run2d):
    """Every fluid centre shows a colour-map colour and every wall centre grey, in every
    frame, under one camera computed for the whole run; all of it left of the bar strip."""
    r, cam = _camera(run2d, range(3), SIZE_2D)
    walls = rd._points3(r.walls["pos"])
    wc, wr = _project(cam, walls, SIZE_2D)
    assert wc.min() >= 0 and wc.max() < SIZE_2D[0] * (1 - rd._BAR_STRIP)
    assert wr.min() >= 0 and wr.max() < SIZE_2D[1]
    for k, path in enumerate(speed2d):
        img = _img(path)
        c, row = _project(cam, rd._points3(r.frame(k)["pos"]), SIZE_2D)
        assert _chromatic(img)[row, c].all()
        wall_px = img[wr, wc]
        assert (np.abs(wall_px - (168, 168, 168)).max(axis=-1) <= 2).all()


def test_2d_particle_pixels_cover_their_disc_area(speed2d, run2d):
    """At t = 0 the fluid discs (radius dx/2, spacing dx) do not overlap: the coloured pixels
    cover n pi/4 (dx * pixels per metre)^2, up to the rasterisation of ~11 px discs."""
    r, cam = _camera(run2d, range(3), SIZE_2D)
    img = _img(speed2d[0])
    body = _chromatic(img)[:, : int(SIZE_2D[0] * (1 - rd._BAR_STRIP))]
    n = r.frame(0)["pos"].shape[1]
    disc_px = cam.pixels_per_metre(SIZE_2D[1]) * r.scene.dx
    expected = n * np.pi / 4 * disc_px**2
    assert 0.85 < body.sum() / expected < 1.15
    assert 8 < disc_px < 14  # the discs are large enough for this to mean something


def _bar_column(img, strip):
    """The column of the colour bar: the longest run of colour-map pixels in the strip."""
    w = img.shape[1]
    x0 = int(w * (1 - strip))
    chroma = _chromatic(img[:, x0:])
    col = int(np.argmax(chroma.sum(axis=0)))
    rows = np.nonzero(chroma[:, col])[0]
    return img[rows, x0 + col], rows


def test_2d_colour_bar_shows_the_map_and_is_fixed_over_the_run(pressure2d):
    imgs = [_img(p) for p in pressure2d]
    colours, rows = _bar_column(imgs[0], rd._BAR_STRIP)
    assert len(rows) > 0.6 * SIZE_2D[1]
    assert len({tuple(c) for c in colours}) > 100
    viridis = colormaps["viridis"]
    np.testing.assert_allclose(colours[0], np.array(viridis(1.0)[:3]) * 255, atol=6)
    np.testing.assert_allclose(colours[-1], np.array(viridis(0.0)[:3]) * 255, atol=6)
    x0 = int(SIZE_2D[0] * (1 - rd._BAR_STRIP))
    for other in imgs[1:]:  # bar, labels and title: the same pixels in every frame
        np.testing.assert_array_equal(other[:, x0:], imgs[0][:, x0:])


def test_2d_colours_are_the_field_through_the_colour_map(pressure2d, run2d):
    """Flat discs: the pixel at each centre is viridis((p - lo) / (hi - lo)), 256 steps."""
    r, cam = _camera(run2d, range(3), SIZE_2D)
    lo, hi = rd.color_range(r, "p", range(3))
    lut = (colormaps["viridis"](np.linspace(0, 1, 256))[:, :3] * 255)
    for k in (0, 2):
        f = r.frame(k)
        c, row = _project(cam, rd._points3(f["pos"]), SIZE_2D)
        # skip centres that a neighbour's disc (radius dx/2, +1 px) may cover
        d2 = np.sum((f["pos"][:, :, None] - f["pos"][:, None, :]) ** 2, axis=0)
        np.fill_diagonal(d2, np.inf)
        alone = d2.min(axis=1) > (0.6 * r.scene.dx) ** 2
        assert alone.sum() > 0.5 * alone.size
        idx = np.clip(((f["p"] - lo) / (hi - lo) * 256).astype(int), 0, 255)
        got = _img(pressure2d[k])[row, c]
        np.testing.assert_allclose(got[alone], lut[idx][alone], atol=4)


def test_hydrostatic_start_is_coloured_by_depth(pressure2d, run2d):
    """At t = 0 the column is at rest: pressure grows with depth, so the pixels of the bottom
    row sit higher up the colour map than the top row's, by their pressure difference."""
    r, cam = _camera(run2d, range(3), SIZE_2D)
    f = r.frame(0)
    lo, hi = rd.color_range(r, "p", range(3))
    lut = (colormaps["viridis"](np.linspace(0, 1, 256))[:, :3] * 255)
    c, row = _project(cam, rd._points3(f["pos"]), SIZE_2D)
    px = _img(pressure2d[0])[row, c]
    place = np.argmin(np.sum((px[:, None, :] - lut[None]) ** 2, axis=-1), axis=1) / 256
    y, dx = f["pos"][1], r.scene.dx
    bottom, top = y < y.min() + dx / 2, y > y.max() - dx / 2
    rise = (f["p"][bottom].mean() - f["p"][top].mean()) / (hi - lo)
    assert rise > 0.25
    assert place[bottom].mean() - place[top].mean() == pytest.approx(rise, abs=0.01)


def test_pressure_and_speed_pictures_differ(speed2d, pressure2d):
    a, b = _img(speed2d[1]), _img(pressure2d[1])
    fluid = _chromatic(a) & _chromatic(b)
    fluid[:, int(SIZE_2D[0] * (1 - rd._BAR_STRIP)):] = False
    differ = np.abs(a - b).max(axis=-1) > 10
    assert fluid.sum() > 1000 and (differ & fluid).sum() > 0.3 * fluid.sum()


def test_walls_can_be_hidden(run2d, offscreen, tmp_path):
    (one,) = rd.render(run2d, tmp_path / "nowalls.png", frames="0", walls=False, size=SIZE_2D)
    r, cam = _camera(run2d, [0], SIZE_2D)
    wc, wr = _project(cam, rd._points3(r.walls["pos"]), SIZE_2D)
    assert (_img(one)[wr, wc] == 255).all()


def test_clim_override_and_scalar_bar_title(run2d, offscreen):
    r = s.load(run2d)
    painter = rd.FramePainter(r, [0, 1], color="rho", clim=(990, 1010), size=(200, 120))
    try:
        painter.show(1)
        assert painter.clim == (990.0, 1010.0)
        assert "density (kg/m\u00b3)\n" in painter.plotter.scalar_bars.keys()
    finally:
        painter.close()


def test_colour_range_rules(run2d):
    r = s.load(run2d)
    lo, hi = rd.color_range(r, "speed", range(3))
    top = max(rd.color_values(r.frame(k), "speed").max() for k in range(3))
    assert lo == 0.0 and 0 < hi <= top
    ulo, uhi = rd.color_range(r, "u", range(3))
    assert ulo == -uhi and uhi > 0


# -- 3D ------------------------------------------------------------------------------------


def test_3d_frames_show_the_fluid_in_front_of_the_cut_away_walls(run3d, offscreen, tmp_path):
    paths = rd.render(run3d, tmp_path / "f3", color="speed", size=SIZE_3D)
    (bare,) = rd.render(run3d, tmp_path / "bare.png", frames="0", walls=False, size=SIZE_3D)
    r, cam = _camera(run3d, range(3), SIZE_3D)
    lo, hi = rd.scene_bounds(r, range(3))
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    cc, cr = _project(cam, corners, SIZE_3D)
    assert cc.min() >= 0 and cc.max() < SIZE_3D[0] * (1 - rd._BAR_STRIP)
    assert cr.min() >= 0 and cr.max() < SIZE_3D[1]
    assert len(paths) == 3
    for p in paths:
        img = _img(p)
        assert img.shape == (SIZE_3D[1], SIZE_3D[0], 3)
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50  # shaded spheres, bar, text
        grey = (np.ptp(img, axis=-1) <= 3) & (img.min(axis=-1) < 235) & (img.min(axis=-1) > 40)
        assert grey.mean() > 0.05  # the walls left standing
    # every fluid centre lands on fluid (itself or one in front), never on the background
    no_walls = _img(bare)
    c, row = _project(cam, rd._points3(r.frame(0)["pos"]), SIZE_3D)
    assert (no_walls[row, c] < 250).any(axis=-1).all()
    # no wall stands in front of the fluid: inside its silhouette, the pixels are the same
    fluid = (no_walls < 250).any(axis=-1)
    fluid[:, int(SIZE_3D[0] * (1 - rd._BAR_STRIP)):] = False
    inner = fluid[1:-1, 1:-1] & fluid[:-2, 1:-1] & fluid[2:, 1:-1] & fluid[1:-1, :-2] \
        & fluid[1:-1, 2:]
    same = (_img(paths[0])[1:-1, 1:-1] == no_walls[1:-1, 1:-1]).all(axis=-1)
    assert inner.sum() > 500 and same[inner].mean() > 0.99


def test_3d_cutaway_drops_the_walls_facing_the_camera(run3d):
    r = s.load(run3d)
    tank = r.scene_dict["tanks"][0]
    lo, hi = np.array(tank["lo"]), np.array(tank["hi"])
    kept = rd.visible_walls(r)
    walls = r.walls["pos"].T
    d = rd.view_direction_3d()
    assert d[0] > 0 and d[1] < 0 and d[2] > 0  # camera front (-y), right (+x), above
    # the front and right walls are gone, but for the edges they share with the floor and
    # the back and left walls
    front = (kept[:, 1] < lo[1]) & (kept[:, 2] >= lo[2]) & (kept[:, 0] >= lo[0])
    right = (kept[:, 0] > hi[0]) & (kept[:, 2] >= lo[2]) & (kept[:, 1] <= hi[1])
    assert not front.any() and not right.any()
    assert len(kept) < len(walls)
    keep_set = {tuple(p) for p in np.round(kept, 9)}
    back = walls[:, 1] > hi[1]
    left = walls[:, 0] < lo[0]
    floor = (walls[:, 2] < lo[2]) & (walls[:, 1] >= lo[1]) & (walls[:, 0] <= hi[0])
    for part in (back, left, floor):
        assert part.any() and all(tuple(p) in keep_set for p in np.round(walls[part], 9))


# -- movies --------------------------------------------------------------------------------


def test_movie_without_imageio_says_what_to_install(run2d, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(RuntimeError, match=r"pip install 'sphnumba\[movie\]'"):
        rd.render(run2d, tmp_path / "m.mp4")
    assert not (tmp_path / "m.mp4").exists()


def test_movie(run2d, offscreen, tmp_path):
    pytest.importorskip("imageio_ffmpeg", reason="optional extra [movie] not installed")
    import imageio.v3 as iio

    (out,) = rd.render(run2d, tmp_path / "m.mp4", size=(320, 180), fps=5)
    frames = iio.imread(out)
    assert frames.shape == (3, 180, 320, 3)
    assert iio.immeta(out)["fps"] == 5.0


# -- bad requests: clear errors, before anything is drawn ------------------------------------


@pytest.mark.parametrize("kw, exc, message", [
    (dict(color="vorticity"), ValueError, "unknown colour field 'vorticity'.*speed, u, v, p"),
    (dict(color="w"), ValueError, "3D runs only"),
    (dict(frames="3:"), ValueError, "frame 3 is out of range: the file has 3 frames"),
    (dict(frames="-4"), ValueError, "frame -4 is out of range"),
    (dict(frames="2:1"), ValueError, "selects no frame"),
    (dict(frames="a:b"), ValueError, "not a frame range"),
    (dict(every=0), ValueError, "--every must be"),
    (dict(clim=(2.0, 1.0)), ValueError, "LO < HI"),
    (dict(size=(0, 100)), ValueError, "--size"),
    (dict(style="blobs"), ValueError, "unknown --style"),
])
def test_bad_requests(run2d, tmp_path, kw, exc, message):
    out = tmp_path / "frames"
    with pytest.raises(exc, match=message):
        rd.render(run2d, out, **kw)
    assert not out.exists()


def test_bad_outputs(run2d, tmp_path):
    with pytest.raises(FileNotFoundError, match="no such results file"):
        rd.render(tmp_path / "missing.h5", tmp_path / "f")
    with pytest.raises(ValueError, match="folder.*png.*mp4"):
        rd.render(run2d, tmp_path / "x.gif")
    with pytest.raises(ValueError, match="3 frames are selected"):
        rd.render(run2d, tmp_path / "one.png")
    with pytest.raises(ValueError, match="even width and height"):
        rd.render(run2d, tmp_path / "m.mp4", size=(321, 180))
    with pytest.raises(FileNotFoundError, match="does not exist"):
        rd.render(run2d, tmp_path / "no" / "frames")
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "frame_000001.png").write_bytes(b"keep me")
    with pytest.raises(FileExistsError, match="--overwrite"):
        rd.render(run2d, taken)
    assert (taken / "frame_000001.png").read_bytes() == b"keep me"
    assert sorted(p.name for p in taken.iterdir()) == ["frame_000001.png"]


def test_cli_render_errors_and_success(run2d, offscreen, tmp_path, capsys):
    assert main(["render", str(tmp_path / "missing.h5"), "--out", str(tmp_path / "f")]) == 2
    assert "no such results file" in capsys.readouterr().err
    assert main(["render", str(run2d), "--out", str(tmp_path / "f"), "--frames=5:"]) == 2
    assert "out of range" in capsys.readouterr().err
    out = tmp_path / "last.png"
    assert main(["render", str(run2d), "--out", str(out), "--frames=-1", "--color", "p",
                 "--no-walls", "--size", "200", "120"]) == 0
    assert Image.open(out).size == (200, 120)


def test_view_without_a_display_says_so(run2d, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    with pytest.raises(RuntimeError, match="no display.*sphnumba render"):
        rd.view(run2d)


def test_offscreen_probe_reports_a_crash_as_a_reason(monkeypatch):
    """A window class VTK cannot make crashes the child process, not this one."""
    monkeypatch.setenv("VTK_DEFAULT_OPENGL_WINDOW", "vtkNoSuchWindow")
    ok, why = rd.offscreen_support.__wrapped__()
    assert not ok
    assert "cannot render offscreen" in why and "apt-get install" in why
