"""Dam break 2D wall pressure against Buchner (2002), sensor P1.

Set-up (as used by Marrone et al. 2011 and Adami et al. 2012 for this experiment): a
water column 2H wide and H high against the left wall of a tank 5.366H long (open top,
walls ``WALL_HEIGHT`` H high); the pressure probe sits on the far (right) wall at y = 0.2H.
Results in t* = t sqrt(g/H) and p* = p / (rho0 g H).

Reference: B. Buchner, "Green water on ship-type offshore structures", PhD thesis,
TU Delft (2002); sensor P1 as digitised by TrixiParticles.jl, jax-sph and PySPH (three
independent read-offs, in ``sphnumba/validation/data``, citations in their headers).
"""

from __future__ import annotations

import math

import numpy as np

import sphnumba as s

from ...probes import PressureProbe
from ..case import Case, Metric, Plot, Series
from ..measure import finish, read_reference, timed_run

H_COLUMN = 0.6  # m (Marrone et al. 2011; the results are scaled by H)
TANK_LENGTH = 5.366  # in H
PROBE_HEIGHT = 0.2  # in H
T_END = 7.5  # in t*
SAMPLE = 0.002  # s between probe samples (dt* = 0.008)
REFERENCES = (
    ("TrixiParticles.jl digitisation", "trixi_buchner2002_exp_P1.csv"),
    ("jax-sph digitisation", "jaxsph_buchner2002_P1.csv"),
    ("PySPH digitisation", "pysph_buchner2002_2d_dambreak_wall_pressure.csv"),
)
IMPACT_LEVEL = 0.2  # p* that marks the first impact (the digitised noise before it < 0.17)
PLATEAU = (3.3, 5.3)  # t* window of the quasi-steady run-up pressure
FIRST_PEAK = (2.4, 3.3)
SECOND_PEAK = (5.4, 6.4)  # the plunging wave falling back
READ_OFF = 0.02  # read-off error of digitised curves: 1-2 % of full scale (p* ~ 1)
#: uncertainty of the experiment's time origin in t* (gate release), as for Martin &
#: Moyce: digitisations and gate corrections differ by 0.1-0.2 in dimensionless time
TIME_ORIGIN = 0.2


#: wall height over H, high enough to keep the run-up inside the tank: with 3H walls the
#: run-up jet of the returning wave at the left wall rose above them at H/dx = 320 (a
#: particle at y = 3.2H at t = 1.35 s, t* = 5.5) and left the domain before the run
#: ended; fluid thrown that high falls back near the left wall, 5.4H from the probe
WALL_HEIGHT = 5.0


def tank_length(dx: float) -> float:
    """Inner tank length [m]: 5.366 H rounded to a whole number of spacings, so that the
    wall lattice closes at the far corner (with a length that is not a multiple of dx
    the floor's last row stops up to dx short of the wall's first column and leaves a
    slit that particles fall through)."""
    return round(TANK_LENGTH * H_COLUMN / dx) * dx


def wall_pressure_scene(dx: float, fluid: s.Fluid | None = None) -> s.Scene:
    """The Buchner (2002) tank at spacing ``dx`` [m] (see module docstring); ``fluid``
    replaces the case's water (alpha = 0.02, also against the walls)."""
    H = H_COLUMN
    # the fastest flow is Ritter's dam-break front, 2 sqrt(g H) (the scene's default
    # guess, sqrt(2 g H), is lower): c0 = 10 x that
    u_max = 2.0 * math.sqrt(9.81 * H)
    sc = s.Scene(dim=2, dx=dx, fluid=fluid or s.Fluid(alpha=0.02), max_speed=u_max,
                 name="dam-break-buchner-2d")
    sc.add_tank(lo=(0.0, 0.0), hi=(tank_length(dx), WALL_HEIGHT * H), open=("top",))
    sc.add_block(lo=(0.0, 0.0), hi=(2 * H, H), hydrostatic=True)
    return sc


def impact_time(t: np.ndarray, p: np.ndarray) -> float:
    """First t* at which p* reaches IMPACT_LEVEL, interpolated linearly between samples
    (NaN if never)."""
    hit = np.flatnonzero(p >= IMPACT_LEVEL)
    if hit.size == 0:
        return math.nan
    k = int(hit[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (IMPACT_LEVEL - p[k - 1]) / (p[k] - p[k - 1]) * (t[k] - t[k - 1]))


#: coarsest H/dx the tolerances are claimed for: the quick resolutions (H/dx <= 16)
#: put at most 4 particle rows below the probe (0.2 H), too few to resolve the thin
#: impinging jet; from H/dx = 40 there are 8
RESOLVED = 40
SMOOTH = 0.1  # t* width of the moving average used for peaks and figures


def moving_average(t: np.ndarray, p: np.ndarray, width: float) -> np.ndarray:
    """Centred moving average of p over a window ``width`` wide in t (samples evenly
    spaced)."""
    if t.size < 2:
        return p.copy()
    k = max(1, int(round(width / float(np.median(np.diff(t))))))
    kernel = np.ones(k) / k
    padded = np.pad(p, (k // 2, k - 1 - k // 2), mode="edge")
    return np.convolve(padded, kernel, mode="valid")


def _window(t, p, lo_hi) -> np.ndarray:
    return p[(t >= lo_hi[0]) & (t <= lo_hi[1])]


def reference_numbers() -> dict:
    """Impact time, plateau mean and spread, and peaks of each digitisation, and the
    tolerances derived from them."""
    per = []
    for _, name in REFERENCES:
        t, p = read_reference(name)
        w = _window(t, p, PLATEAU)
        per.append(dict(impact=impact_time(t, p), plateau=float(w.mean()),
                        plateau_std=float(w.std()),
                        peak1=float(_window(t, p, FIRST_PEAK).max()),
                        peak2=float(_window(t, p, SECOND_PEAK).max())))
    mean = {k: float(np.mean([d[k] for d in per])) for k in per[0]}
    spread = {k: float(np.ptp([d[k] for d in per])) for k in per[0]}
    # the plateau: the experiment's own fluctuation in the window, plus the read-off
    # error and the spread between digitisations, relative to the mean plateau
    plateau_tol = (mean["plateau_std"] + READ_OFF + spread["plateau"]) / mean["plateau"]
    return dict(per=per, mean=mean, spread=spread, plateau_tol=plateau_tol,
                impact_tol=TIME_ORIGIN + spread["impact"])


REF = reference_numbers()


def run(dx: float, mode: str, sim_kw: dict, fluid: s.Fluid | None = None):
    """Run the Buchner dam break at spacing ``dx`` [m] to t* = 7.5 (``fluid``: see
    ``wall_pressure_scene``); returns the CaseRun."""
    H = H_COLUMN
    scene = wall_pressure_scene(dx, fluid)
    g = float(np.linalg.norm(scene.gravity))
    rho0 = scene.fluid.rho0
    point = (tank_length(dx), PROBE_HEIGHT * H)
    wall = PressureProbe(point, method="wall", normal=(1.0, 0.0), name="wall")
    kernel = PressureProbe(point, method="kernel", name="kernel")
    sim = s.Simulation(scene, **sim_kw)
    sim.add_observer(wall, every_time=SAMPLE)
    sim.add_observer(kernel, every_time=SAMPLE)
    wall_time = timed_run(sim, T_END * math.sqrt(H / g))
    t = wall.times * math.sqrt(g / H)
    p = wall.values / (rho0 * g * H)
    pk = kernel.values / (rho0 * g * H)
    m = REF["mean"]
    plateau = float(_window(t, p, PLATEAU).mean())
    smooth = moving_average(t, p, SMOOTH)
    metrics = dict(
        impact_time_err=impact_time(t, p) - m["impact"],
        plateau_rel_err=plateau / m["plateau"] - 1.0,
        plateau_kernel_rel_err=float(_window(t, pk, PLATEAU).mean()) / m["plateau"] - 1.0,
        first_peak=float(_window(t, smooth, FIRST_PEAK).max()),
        second_peak=float(_window(t, smooth, SECOND_PEAK).max()),
        second_peak_time=float(t[(t >= SECOND_PEAK[0]) & (t <= SECOND_PEAK[1])][
            np.argmax(_window(t, smooth, SECOND_PEAK))]),
    )
    series = {"p_wall": {"x": t.tolist(), "y": p.tolist()},
              "p_wall_smoothed": {"x": t.tolist(), "y": smooth.tolist()},
              "p_kernel_smoothed": {"x": t.tolist(),
                                    "y": moving_average(t, pk, SMOOTH).tolist()}}
    return finish(sim, metrics, series, wall_time)


def _refs() -> list[Series]:
    return [Series(label, *map(tuple, read_reference(name))) for label, name in REFERENCES]


_M, _S = REF["mean"], REF["spread"]
DESCRIPTION = f"""\
Column 2H wide and H = {H_COLUMN} m high against the left wall of an open tank
{TANK_LENGTH}H long (walls {WALL_HEIGHT:g}H high), WCSPH alpha = 0.02 (also against the walls),
c0 = 10 x 2 sqrt(g H) (Ritter's front speed). Probe P1 on the far wall at
y = {PROBE_HEIGHT}H: the wall pressure probe of `sphnumba.probes` (mean Adami wall
pressure of the first wall row within h of the probe point along the wall, carried to
the face), sampled every {SAMPLE} s; the Shepard-interpolated fluid pressure at the same
point is reported as a cross-check (`plateau_kernel_rel_err`).

- impact time: first t* with p* >= {IMPACT_LEVEL}, minus the digitisations' mean
  ({_M['impact']:.3f}; they agree within {_S['impact']:.3f}); tolerance: the time-origin
  uncertainty {TIME_ORIGIN} in t* plus that spread;
- plateau: mean p* over t* in {PLATEAU[0]}..{PLATEAU[1]} relative to the digitisations'
  mean ({_M['plateau']:.3f}); tolerance: the experiment's own fluctuation in the window
  (std {_M['plateau_std']:.3f}) plus the read-off error ({READ_OFF}) plus the spread
  between digitisations ({_S['plateau']:.3f}), over the mean:
  {100 * REF['plateau_tol']:.1f} %;
- peaks, reported, not checked: maxima of the moving average over {SMOOTH} in t* (the
  raw WCSPH signal carries acoustic spikes many times the experiment's peak), the first
  in t* {FIRST_PEAK[0]}..{FIRST_PEAK[1]} (experiment {_M['peak1']:.2f}) and the second,
  when the plunging wave falls back, in {SECOND_PEAK[0]}..{SECOND_PEAK[1]} (experiment
  {_M['peak2']:.2f} at t* = 5.83).

The tolerances are checked from H/dx = {RESOLVED} on (8 particle rows below the probe);
coarser runs are reported unchecked. The tank length is rounded to a whole number of
particle spacings (by at most dx/2, which moves the impact by less than 0.25 dx/H in t*):
otherwise the wall lattice leaves a slit at the far corner that particles fall through.
The probe height follows the PySPH set-up (0.2H); the TrixiParticles.jl file's header
places the sensor centre at 0.16 m = 0.267H for H = 0.6 m.
"""

CASES = (
    Case(
        name="dam-break-wall-pressure-2d",
        title="Dam break 2D: pressure on the far wall (Buchner 2002, sensor P1)",
        reference=("B. Buchner, PhD thesis, TU Delft (2002), sensor P1; digitised by "
                   "TrixiParticles.jl, jax-sph and PySPH"),
        description=DESCRIPTION,
        length_name="H",
        length=H_COLUMN,
        resolutions={"quick": (10, 12, 16), "full": (40, 80, 160, 320)},
        run=run,
        metrics=(
            Metric("impact_time_err", "first impact time t* (sim - exp)",
                   tolerance=REF["impact_tol"], min_resolution=RESOLVED,
                   basis=f"time-origin uncertainty {TIME_ORIGIN} in t* plus the spread "
                         f"between digitisations"),
            Metric("plateau_rel_err", "plateau p*, relative error (wall probe)",
                   tolerance=REF["plateau_tol"], min_resolution=RESOLVED,
                   basis="the experiment's fluctuation in the window + read-off error + "
                         "spread between digitisations"),
            Metric("plateau_kernel_rel_err", "plateau p*, relative error (kernel probe)"),
            Metric("first_peak", "first peak p*", error=False),
            Metric("second_peak", "second peak p*", error=False),
            Metric("second_peak_time", "second peak t*", error=False),
        ),
        primary="plateau_rel_err",
        plots=(
            Plot("p_wall_smoothed", f"pressure at P1, wall probe, moving average over "
                 f"{SMOOTH} in t*", "t* = t sqrt(g/H)", "p* = p / (rho0 g H)", _refs,
                 ylim=(-0.2, 2.0)),
            Plot("p_kernel_smoothed", f"pressure at P1, kernel probe, moving average over "
                 f"{SMOOTH} in t*", "t* = t sqrt(g/H)", "p* = p / (rho0 g H)", _refs,
                 ylim=(-0.2, 2.0)),
            Plot("p_wall", "pressure at P1, wall probe, every sample", "t* = t sqrt(g/H)",
                 "p* = p / (rho0 g H)", _refs, ylim=(-0.2, 3.0)),
        ),
    ),
)
