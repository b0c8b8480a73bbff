"""Hydrostatic tank, 2D and 3D: water at rest must carry p(y) = rho0 g (H - y).

Reference (analytic): with the lattice masses m_i, the pressure that holds the column
up is its weight over the floor area, p_b = g sum(m) / W^(d-1), and p(y) = p_b - rho0 g y
below the surface; the matching density is the Tait inverse of p(y). Every number is
averaged over the last ``window`` seconds, after the start-up has settled: over the
frames (every 0.05 s), except the floor pressure (every solver) and, for PCISPH and IISPH,
the bottom fit and the particle pressures, densities and positions the profile is
interpolated from, which are averaged over every step of the window (one implicit step's
pressure depends on where its iteration stopped). The profile is checked on the SPH
interpolant of the particle pressures at the particles (see DESCRIPTION for why).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

import sphnumba as s

from ...physics.eos import hydrostatic_density
from ...probes import kernel_pressure_at_points, wall_pressure_at
from ...scene.cases import H_TANK
from ..case import Case, Metric, Plot, Series
from ..measure import finish, timed_run

WIDTH = 1.0  # the tank is 1 m wide (1 x 1 m in 3D)
FRAME = 0.05  # s between samples
# The 2D tank runs the Wendland C2 kernel at h = 2 dx. With the cubic spline at h = 1.3 dx
# the square lattice at rest rearranges by itself: its interior particles moved 0.075 /
# 0.96 / 1.37 spacings (RMS) by t = 2 s at H/dx = 80 / 160 / 320 (H100, float32;
# float64 delays it, 0.40 spacings at 160), and the rearranged lattice's density
# scatter (2.6e-4) put the bottom pressure 1.5 % high. The Wendland kernels do not pair
# (Dehnen & Aly 2012, MNRAS 425, 1068): the same runs moved 0.010 spacings,
# bottom pressure -0.04 / -0.06 % at 160 / 320 (validation/hydrostatic_lattice.py,
# docs/gpu.md, session 15). PCISPH and IISPH gain too up to H/dx = 160 (PCISPH ran
# through 160, where with the cubic spline it threw a particle out of the tank). The 3D
# tank runs 1 s and keeps the library's default.
SCENE_KW = {2: dict(kernel="wendland_c2", h_factor=2.0), 3: {}}
# With it, at H/dx = 320 the implicit solvers' mean-error stop lets the first solves end
# after 2 sweeps (the compression sits in the floor rows, diluted by 320 rows): IISPH's
# column fell through the floor within 0.1 s, PCISPH threw a particle over the wall.
# A floor on the sweeps carries them through (H100, session 15: IISPH 10, PCISPH 6).
# PCISPH then passes every check at 320. IISPH with the floor alone kept ringing (u_rms
# 1.3 % of sqrt(g H) to the end, floor +2.0 %); without the Chebyshev acceleration
# alone it ran through once and broke up once (376 particles out at 0.47 s, session
# 16). With both, the floor and no Chebyshev, its lattice stays put: bottom fit
# +0.04 %, u_max 0.0025 m/s at 2 s (H100, session 16, validation/hydrostatic_lattice.py).
IMPLICIT_2D = {"pcisph": {"solver_options": {"min_iterations": 6}},
               "iisph": {"solver_options": {"min_iterations": 10, "chebyshev": None}}}
# In the 3D tank (1 s, H/dx <= 80) the same settings changed nothing that fails: PCISPH's
# floor -0.66 % against -0.59 %, IISPH's -1.03 % against -1.02 % at H/dx = 80, and
# IISPH's steps cost 2.7 times as much (H100, session 16), so 3D keeps the defaults.
IMPLICIT = {2: IMPLICIT_2D, 3: {}}

DESCRIPTION = """\
Water H = 1 m deep at rest in an open tank 1 m wide (1 x 1 m in 3D), started from the
hydrostatic density, WCSPH with artificial viscosity alpha = 0.25 (the case's default);
in 2D with the Wendland C2 kernel at h = 2 dx (the cubic spline's square lattice
rearranges by itself at H/dx >= 160 within the 2 s and biases the pressure by 1.5 %),
in 3D with the cubic spline at h = 1.3 dx.
Measured over the last part of the run (2D: t = 1.5 .. 2 s; 3D: 0.7 .. 1 s), over its
frames (every 0.05 s) unless said otherwise:

- floor pressure: the wall pressure probe (`sphnumba.probes`, Adami extrapolation,
  carried from the first wall row to the floor face) averaged over the floor away from
  the corners (2h), relative to p_b = g sum(m) / W^(d-1), averaged over every step of
  the window (an implicit solver's pressure in one step depends on where its iteration
  stopped: PCISPH's wall force on the 2D tank is 0.84 / 1.00 / 1.16 of the weight after
  6 / 7 / 8 corrections, so frames scatter by several %);
- bottom pressure (fit): a linear fit of the fluid pressure against height, between 2h
  above the floor and 3h below the surface, extrapolated to the floor (PCISPH and IISPH:
  averaged over every step of the window, as the floor; WCSPH: over the frames);
- profile: RMS error, over rho0 g H, against p_b - rho0 g y, of the pressure field the
  SPH discretisation represents: at each particle, the Shepard-normalised kernel
  interpolant of the time-averaged particle pressures over the fluid,
  p~_i = sum_j V_j p_j W_ij / sum_j V_j W_ij with V_j = m_j / rho_j (what the kernel
  pressure probe of `sphnumba.probes` reads), at the time-averaged particles; over all
  particles and over the interior (2h above the floor to 3h below the surface).
  PCISPH and IISPH: the pressure, density and position of each particle averaged over
  every step of the window, as the floor (the 11 frames of PCISPH at H/dx = 40 scatter by
  8 % of rho0 g H at the floor and left the particle profile 2.0 % off, the steps
  1.1 %); WCSPH: over the frames. The mean of each step's interpolant instead changes
  the RMS by less than 2e-5 (quick runs, 2D and 3D).
  Why the interpolant and not the particle values: the momentum equation sees the
  pressure only through kernel sums over neighbours, and the particle values carry
  steady patterns that the symmetric SPH pressure gradient hardly feels (so nothing
  removes them, and no probe reads them): a row-to-row (odd-even) oscillation of up to
  2 % below the free surface, whose top row reads p = 0 where the exact value is
  rho0 g dx/2, and a particle-to-particle one of ~3 % in the lowest rows; their force on
  the fluid is a few % of g, against ~1 g for a gradient of that size. They leave the
  particle RMS (`profile_rms_particles`, reported, not checked) at 0.61 / 1.41 / 1.51 %
  (WCSPH / PCISPH / IISPH, 2D, H/dx = 60) where the interpolant is 0.19 / 0.47 /
  0.16 %. The interpolant is no blind filter: it reproduces a linear field exactly in
  the interior of a lattice, keeps about a tenth of a row-to-row oscillation (0.09 in
  2D, 0.11 in 3D; cubic spline, h = 1.3 dx) and 0.05 % (3D: 0.2 %) of a checkerboard,
  and it shows smooth errors in full (PCISPH's 0.47 % at H/dx = 60 is such a one: up to
  +0.44 % in the lowest quarter, -0.4 to -0.7 % in the upper half). Its own cost is at
  the floor and the free surface, where the fluid-only support is cut (on the exact
  field the lowest row reads 0.32 rho0 g dx low and the top row as much high): on the
  exact profile at the same particles that alone is 0.48 / 0.17 / 0.09 % at H/dx = 20 /
  40 / 60 (2D) and 1.3 / 1.0 / 0.64 % at 10 / 12 / 16 (3D), left in the number (the
  reference is the analytic profile, not its interpolant). Raw output and commands:
  docs/validation/hydrostatic-interpolant-cpu/;
- density: RMS of rho / rho_ref(y) - 1 over the interior particles, per frame, with
  rho_ref the Tait equation's hydrostatic density for WCSPH and rho0 for PCISPH and
  IISPH (which hold the density at rho0 within their max_error, the tolerance checked
  for them);
- compression: mean over all fluid particles of max(0, rho/rho0 - 1), per frame, checked
  for PCISPH and IISPH against their own bound;
- velocity noise: RMS particle speed over sqrt(g H), per frame; kinetic energy over the
  potential energy m g H / 2 of the column.
"""

BASIS_PRESSURE = (
    "analytic reference (no scatter); 1 % of rho0 g H is the accuracy a weakly "
    "compressible model promises when c0 = 10 u_max lets density vary by about 1 %")
BASIS_DENSITY = (
    "the density change that shifts the pressure by 1 % of rho0 g H under the Tait "
    "equation: 0.01 g H / c0^2 with c0 = 10 sqrt(2 g H), the same 1 % budget as the "
    "pressure (weakly compressible solvers); PCISPH and IISPH: their own density "
    "tolerance (default max_error) against rho0")
BASIS_VELOCITY = (
    "analytic reference 0; the water must stay two orders of magnitude below the "
    "velocity scale sqrt(g H) it would reach if released")


#: the incompressible solvers' own density bound (their default max_error), on the mean
#: compression mean(max(0, rho/rho0 - 1)): IISPH bounds that mean by 0.1 %, PCISPH the
#: largest compression by 1 %, which bounds the mean too
IMPLICIT_COMPRESSION_TOLERANCE = {"iisph": 1e-3, "pcisph": 1e-2}
#: their RMS density error against rho0 is reported, not checked: a column held at a
#: mean compression e grows it with depth (0 at the surface, ~2e at the floor), an RMS
#: of ~1.15 e from the profile alone
IMPLICIT_DENSITY_TOLERANCE = {"iisph": None, "pcisph": None}
BASIS_COMPRESSION = (
    "the solver's own accuracy control: IISPH stops when the mean compression is below "
    "max_error (0.1 %), PCISPH when the largest is below 1 %; WCSPH has no such bound "
    "(its density follows the Tait equation: see density_rms)")


def _interior(y: np.ndarray, h: float) -> np.ndarray:
    top = np.max(y)
    return (y > 2 * h) & (y < top - 3 * h)


def floor_pressure(sim) -> float:
    """The floor's wall-probe pressure [Pa] (Adami extrapolation, away from the corners)."""
    sc = sim.scene
    w = sim.wall_fields()
    centre = (0.5 * WIDTH,) * (sc.dim - 1) + (0.0,)
    normal = (0.0,) * (sc.dim - 1) + (-1.0,)
    return wall_pressure_at(w["pos"], w["p"], centre, normal, sc.dx, 0.5 * WIDTH - 2 * sc.h,
                            sc.fluid.rho0 * np.asarray(sc.gravity))


def step_means(sim, t_from: float, readers: dict) -> Callable[[], dict]:
    """Read ``readers`` (name -> fn(sim) -> float or array) after every step from
    ``t_from`` [s] on; returns a function that gives the means of the readings so far
    (a float for a scalar reader, an array of the reader's shape otherwise; running sums,
    so a long window of a large tank costs one array per reader, not one per step)."""
    sums: dict = {k: 0.0 for k in readers}
    count = [0]

    def observe(x):
        if x.t >= t_from - 1e-9:
            for k, fn in readers.items():
                sums[k] = sums[k] + np.asarray(fn(x), dtype=np.float64)
            count[0] += 1

    def means() -> dict:
        if count[0] == 0:
            raise RuntimeError(f"no step reached t = {t_from} s yet")
        return {k: (float(v) / count[0] if np.ndim(v) == 0 else v / count[0])
                for k, v in sums.items()}

    sim.add_observer(observe, every_steps=1)
    return means


def pressure_and_height(sim) -> np.ndarray:
    """The fluid particles' pressure [Pa] and height [m], in id order: a (2, n) array."""
    f = sim.fields()
    return np.stack([f["p"], f["pos"][sim.scene.dim - 1]])


def particle_state(sim) -> np.ndarray:
    """The fluid particles' pressure [Pa], density [kg/m^3] and position [m], in id order:
    a (2 + dim, n) array (rows p, rho, x, (y,) up)."""
    f = sim.fields()
    return np.concatenate([f["p"][None], f["rho"][None], f["pos"]])


def interpolated_pressure(sim, p: np.ndarray, rho: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The SPH interpolant of the particle pressures at each particle [Pa] (Shepard
    normalised, over the fluid: ``sphnumba.probes.kernel_pressure_at_points``), with the
    fluid masses of ``sim`` and the given pressures p (n,) [Pa], densities rho (n,)
    [kg/m^3] and positions pos (dim, n) [m], in id order."""
    sc = sim.scene
    vol = sim.fields()["m"] / rho
    return kernel_pressure_at_points(pos, p, vol, pos, sc.h, sc.kernel)


def bottom_fit(sim) -> float:
    """The fluid pressure's linear fit against height over the interior, at the floor [Pa]."""
    sc = sim.scene
    f = sim.fields()
    y, p = f["pos"][sc.dim - 1], f["p"]
    inner = _interior(y, sc.h)
    return float(np.polyfit(y[inner], p[inner], 1)[1])


def _frame_numbers(sim, p_ref_b: float, g: float) -> dict:
    sc = sim.scene
    up = sc.dim - 1
    f = sim.fields()
    y, p, rho = f["pos"][up], f["p"], f["rho"]
    rho0 = sc.fluid.rho0
    inner = _interior(y, sc.h)
    slope, p_b = np.polyfit(y[inner], p[inner], 1)
    if sim.solver.acoustic_cfl:  # weakly compressible: the Tait equation's density
        rho_ref = hydrostatic_density(rho0, sim.c0, np.maximum(p_ref_b / (rho0 * g) - y, 0.0),
                                      g)
    else:  # PCISPH and IISPH hold every particle at rho0 within their tolerance
        rho_ref = np.full_like(y, rho0)
    p_floor = floor_pressure(sim)
    speed2 = np.sum(f["vel"] ** 2, axis=0)
    compression = float(np.mean(np.maximum(rho / rho0 - 1.0, 0.0)))
    return dict(p_bottom=float(p_b), p_floor=p_floor, compression=compression,
                density_rms=float(np.sqrt(np.mean((rho[inner] / rho_ref[inner] - 1) ** 2))),
                u_rms=float(np.sqrt(np.mean(speed2))), ke=0.5 * float(np.sum(f["m"] * speed2)),
                p=p, rho=rho, pos=f["pos"])


def run_hydrostatic_case(dim: int, dx: float, t_end: float, window: float,
                         sim_kw: dict) -> tuple:
    """Run the tank; returns (metrics, series, sim, wall time [s])."""
    scene = s.make_case(f"hydrostatic-tank-{dim}d", dx=dx, **SCENE_KW[dim])
    sim = s.Simulation(scene, **sim_kw)
    g = float(np.linalg.norm(scene.gravity))
    rho0 = scene.fluid.rho0
    p_ref_b = g * float(sim.fluid.host("m").sum()) / WIDTH ** (dim - 1)
    frames: list[dict] = []
    trace_t, trace_u, trace_ke = [], [], []
    potential = g * float(sim.fluid.host("m").sum()) * 0.5 * H_TANK

    def sample(x):
        fr = _frame_numbers(x, p_ref_b, g)
        trace_t.append(x.t)
        trace_u.append(fr["u_rms"] / math.sqrt(g * H_TANK))
        trace_ke.append(fr["ke"] / potential)
        if x.t >= t_end - window - 1e-9:
            frames.append(fr)

    # the floor reading of every step in the window: PCISPH's pressure in one step depends
    # on how many corrections it took (the wall force of the 2D tank is 0.84 / 1.00 /
    # 1.16 times the weight after 6 / 7 / 8), so frames 0.05 s apart scatter by +-17 %
    # while the average over steps carries the weight (1.0001)
    # (and for PCISPH and IISPH the fitted bottom and every particle's pressure too,
    # whose frames scatter the same way: PCISPH at H/dx = 40, the row means of 11 frames
    # scatter by 8 % of rho0 g H at the floor, and their mean put the profile 1.7 %
    # low; WCSPH's pressure follows its density smoothly, and its steps are ~100 x more)
    readers = {"p_floor": floor_pressure}
    implicit = not sim.solver.acoustic_cfl
    if implicit:
        readers["p_bottom"] = bottom_fit
        readers["state"] = particle_state
    per_step = step_means(sim, t_end - window, readers)
    sim.add_observer(sample, every_time=FRAME)
    wall = timed_run(sim, t_end)
    mean = {k: float(np.mean([fr[k] for fr in frames]))
            for k in ("p_bottom", "density_rms", "compression", "u_rms", "ke")}
    mean.update(per_step())
    if implicit:
        state = mean.pop("state")
        p_mean, rho_mean, pos_mean = state[0], state[1], state[2:]
    else:
        p_mean = np.mean([fr["p"] for fr in frames], axis=0)
        rho_mean = np.mean([fr["rho"] for fr in frames], axis=0)
        pos_mean = np.mean([fr["pos"] for fr in frames], axis=0)
    y_mean = pos_mean[dim - 1]
    p_ref = np.maximum(p_ref_b - rho0 * g * y_mean, 0.0)
    inner = _interior(y_mean, scene.h)
    # the field the SPH discretisation represents: the kernel interpolant of the
    # time-averaged particle pressures at the time-averaged particles (see DESCRIPTION)
    p_smooth = interpolated_pressure(sim, p_mean, rho_mean, pos_mean)
    scale = rho0 * g * H_TANK

    def rms(err):
        return float(np.sqrt(np.mean(err ** 2)) / scale)

    metrics = dict(
        p_floor_err=mean["p_floor"] / p_ref_b - 1.0,
        p_bottom_err=mean["p_bottom"] / p_ref_b - 1.0,
        profile_rms=rms(p_smooth - p_ref),
        profile_rms_interior=rms((p_smooth - p_ref)[inner]),
        profile_l2=float(np.linalg.norm(p_smooth - p_ref) / np.linalg.norm(p_ref)),
        profile_rms_particles=rms(p_mean - p_ref),
        profile_rms_particles_interior=rms((p_mean - p_ref)[inner]),
        density_rms=mean["density_rms"],
        compression_mean=mean["compression"],
        velocity_noise=mean["u_rms"] / math.sqrt(g * H_TANK),
        ke_over_potential=mean["ke"] / potential,
    )
    # pressure profiles, time-averaged, one point per lattice row
    rows = np.round(y_mean / dx - 0.5).astype(int)
    keep = np.unique(rows)
    prof_y = (np.array([y_mean[rows == k].mean() for k in keep]) / H_TANK).tolist()

    def row_means(p):
        return (np.array([p[rows == k].mean() for k in keep]) / scale).tolist()

    series = {"profile": {"x": prof_y, "y": row_means(p_smooth)},
              "profile_particles": {"x": prof_y, "y": row_means(p_mean)},
              "velocity_noise": {"x": trace_t, "y": trace_u},
              "kinetic_energy": {"x": trace_t, "y": trace_ke}}
    return metrics, series, sim, wall


def _analytic_profile() -> list[Series]:
    return [Series("rho0 g (H - y)", (0.0, 1.0), (1.0, 0.0), line=True)]


def _make(dim: int) -> Case:
    t_end, window = (2.0, 0.5) if dim == 2 else (1.0, 0.3)

    def run(dx: float, mode: str, sim_kw: dict):
        metrics, series, sim, wall = run_hydrostatic_case(dim, dx, t_end, window, sim_kw)
        return finish(sim, metrics, series, wall)

    # the profile (SPH interpolant) is within 1 % from H/dx = 20 in 2D (quick runs at
    # H/dx = 20 / 40 / 60: WCSPH 0.43 / 0.22 / 0.19 %, PCISPH 0.64 / 0.50 / 0.47 %, IISPH
    # 0.43 / 0.18 / 0.16 %); in 3D the quick runs reach 0.66 / 1.32 / 0.90 % at H/dx = 16,
    # of which 0.64 % is the interpolant's cut support at the floor and surface, a cost
    # that shrinks with dx; the density error (WCSPH) is within its tolerance at the
    # quick runs' H/dx = 60 in 2D (a quick run ending at 40 read 6.2e-5 against 5e-5)
    resolved = 40
    # c0 follows from the fall height (1 m) alone, the same at every resolution
    c0 = s.make_case(f"hydrostatic-tank-{dim}d").speed_of_sound()

    return Case(
        name=f"hydrostatic-{dim}d",
        title=f"Hydrostatic tank {dim}D: pressure, density and velocity at rest",
        reference="analytic: p(y) = rho0 g (H - y); rho(y) from the Tait equation (WCSPH), "
                  "rho0 (PCISPH, IISPH)",
        description=DESCRIPTION,
        length_name="H",
        length=H_TANK,
        resolutions={"quick": (20, 40, 60) if dim == 2 else (10, 12, 16),
                     "full": (40, 80, 160, 320) if dim == 2 else (20, 40, 60, 80)},
        run=run,
        metrics=(
            Metric("p_floor_err", "floor pressure (wall probe), relative error",
                   tolerance=0.01, basis=BASIS_PRESSURE),
            Metric("p_bottom_err", "bottom pressure (fit of the fluid), relative error",
                   tolerance=0.01, basis=BASIS_PRESSURE),
            Metric("profile_rms", "pressure profile (SPH interpolant at the particles), RMS "
                   "error / (rho0 g H)", tolerance=0.01, basis=BASIS_PRESSURE,
                   min_resolution=resolved),
            Metric("profile_rms_interior", "pressure profile (SPH interpolant), RMS error / "
                   "(rho0 g H), interior"),
            Metric("profile_l2", "pressure profile (SPH interpolant), L2 error / L2 norm of the "
                   "reference"),
            Metric("profile_rms_particles", "particle pressures, RMS error / (rho0 g H) "
                   "(carries the force-free patterns: see the description)"),
            Metric("profile_rms_particles_interior", "particle pressures, RMS error / "
                   "(rho0 g H), interior"),
            Metric("density_rms", "density, RMS relative error, interior",
                   tolerance=0.01 * 9.81 * H_TANK / c0**2, basis=BASIS_DENSITY,
                   min_resolution=resolved, per_solver=IMPLICIT_DENSITY_TOLERANCE),
            Metric("compression_mean", "mean compression mean(max(0, rho/rho0 - 1)), all "
                   "fluid particles", per_solver=IMPLICIT_COMPRESSION_TOLERANCE,
                   basis=BASIS_COMPRESSION),
            Metric("velocity_noise", "velocity noise u_rms / sqrt(g H)", tolerance=0.01,
                   basis=BASIS_VELOCITY),
            Metric("ke_over_potential", "kinetic over potential energy"),
        ),
        primary="p_floor_err",
        solver_settings=IMPLICIT[dim],
        plots=(
            Plot("profile", "time-averaged pressure profile (SPH interpolant, row means)",
                 "y / H", "p / (rho0 g H)", _analytic_profile, markers_only=True),
            Plot("profile_particles", "time-averaged particle pressures (row means)", "y / H",
                 "p / (rho0 g H)", _analytic_profile, markers_only=True),
            Plot("velocity_noise", "velocity noise", "t [s]", "u_rms / sqrt(g H)"),
        ),
    )


CASES = (_make(2), _make(3))
