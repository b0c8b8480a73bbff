"""Dam break 3D onto a box on the floor against the MARIN experiment (Kleefsman et al.
2005; SPHERIC test 2): water heights H1-H4 and pressures P1-P4 on the box.

Reference: K. M. T. Kleefsman, G. Fekken, A. E. P. Veldman, B. Iwanowski, B. Buchner,
J. Comput. Phys. 206 (2005) 363-393, the measurements distributed as SPHERIC
validation test 2 (R. Issa, D. Violeau, 2006), in ``sphnumba/validation/data`` (see the
file's header for its provenance and the order of its height columns). The geometry is
``sphnumba.scene.marin``.
"""

from __future__ import annotations

import math

import numpy as np

import sphnumba as s

from ...probes import kernel_pressure_at_points, wall_pressure_at, water_height_at
from ...scene.marin import (
    BOX_X,
    HEIGHT_PROBES,
    PRESSURE_PROBES,
    WATER_DEPTH,
    centre_line,
)
from ..case import Case, Metric, Plot, Series
from ..measure import finish, read_reference, timed_run

DATA = "kleefsman2005_spheric_test2_P1-P4_H1-H4.csv"
G = 9.81
RHO0 = 1000.0
H = WATER_DEPTH  # the length and height scale [m]
P_SCALE = RHO0 * G * H  # the pressure scale rho0 g H [Pa]
T_SCALE = math.sqrt(H / G)  # the time scale sqrt(H / g) [s]
#: quick runs end after the first impact at P1 (0.38 s in the record) and the arrival at
#: H3 (0.22 s); 1.0 s until session 18, shortened to keep the test suite's end-to-end
#: quick validation within its CI time (its quick checks are all below RESOLVED)
T_END = {"quick": 0.6, "full": 6.0}  # s
SAMPLE = 0.0025  # s between probe samples
SMOOTH = 0.05  # s, width of the moving average applied to pressures (about 0.2 t*)
#: uncertainty of the experiment's time origin (the door's release): 0.2 in
#: t* = t sqrt(g/H), as for the project's other dam breaks (gate corrections of dam-break
#: experiments differ by 0.1-0.2 in t*); 0.047 s here
TIME_ORIGIN = 0.2 * T_SCALE
ARRIVAL_LEVEL = 0.05 * H  # m: H3 counts as wet from this height on
IMPACT_LEVEL = 0.2 * P_SCALE  # Pa: P1's first impact (the record's noise: std 22 Pa)
#: coarsest H/dx the tolerances are claimed for: from H/dx = 40 the box is 12 particle
#: rows high and P1 (0.021 m above the floor) faces its second row; the quick resolutions
#: give it 2 rows
RESOLVED = 40
#: PCISPH's largest step, as a fraction of h / (2 sqrt(g H)). From rest the step is
#: bounded by max_dt alone: with the default 10 ms PCISPH's first step did not converge
#: (50 iterations, 50 % compression) and the water blew up; with 0.25 and 0.2 (4.8 and
#: 3.8 ms at H/dx = 8) particles left the tank within 0.2 s; with 0.1 (1.9 ms) it runs
PCISPH_MAX_DT_CFL = 0.1
HEIGHTS = tuple(HEIGHT_PROBES)  # ("H1", ..., "H4")
PRESSURES = tuple(PRESSURE_PROBES)  # ("P1", ..., "P4")


def moving_average(t: np.ndarray, x: np.ndarray, width: float) -> np.ndarray:
    """Centred moving average of x over a window ``width`` wide in t [s] (samples about
    evenly spaced; the ends padded with the end values)."""
    if t.size < 2:
        return x.copy()
    k = max(1, int(round(width / float(np.median(np.diff(t))))))
    padded = np.pad(x, (k // 2, k - 1 - k // 2), mode="edge")
    return np.convolve(padded, np.ones(k) / k, mode="valid")


def first_crossing(t: np.ndarray, x: np.ndarray, level: float) -> float:
    """First t at which x reaches ``level``, interpolated linearly between samples (NaN
    if never)."""
    hit = np.flatnonzero(x >= level)
    if hit.size == 0:
        return math.nan
    k = int(hit[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - x[k - 1]) / (x[k] - x[k - 1]) * (t[k] - t[k - 1]))


def measured() -> dict[str, np.ndarray]:
    """The measured series: "t" [s], "H1".."H4" [m], "P1".."P4" [Pa] (raw) and
    "P1_smooth".."P4_smooth" (moving average over SMOOTH)."""
    d = read_reference(DATA)
    out = {"t": d[0]}
    for k, name in enumerate(PRESSURES + HEIGHTS):
        out[name] = d[1 + k]
    for name in PRESSURES:
        out[f"{name}_smooth"] = moving_average(out["t"], out[name], SMOOTH)
    return out


def _shift_rms(t: np.ndarray, x: np.ndarray, scale: float) -> float:
    """RMS change of x(t) / scale when the time origin moves by +-TIME_ORIGIN (the larger)."""
    return max(float(np.sqrt(np.mean(((np.interp(t + sign * TIME_ORIGIN, t, x) - x) / scale)
                                     ** 2))) for sign in (-1.0, 1.0))


def reference_numbers() -> dict:
    """Per-probe tolerances, arrival and impact times, and peaks of the record."""
    m = measured()
    t = m["t"]
    tol = {}
    for name in HEIGHTS:
        # a time-origin error, plus the record's own fluctuation about its moving average
        # (splashes and sensor noise that no smooth model follows)
        fluct = float(np.sqrt(np.mean(((m[name] - moving_average(t, m[name], SMOOTH)) / H)
                                      ** 2)))
        tol[name] = _shift_rms(t, m[name], H) + fluct
    dry = t < 0.15  # before the water reaches any pressure sensor
    for name in PRESSURES:
        # a time-origin error, plus the sensor's offset at rest
        offset = abs(float(np.mean(m[name][dry]))) / P_SCALE
        tol[name] = _shift_rms(t, m[f"{name}_smooth"], P_SCALE) + offset
    return dict(
        tol=tol,
        h_tol=float(np.mean([tol[n] for n in HEIGHTS])),
        p_tol=float(np.mean([tol[n] for n in PRESSURES])),
        h3_arrival=first_crossing(t, m["H3"], ARRIVAL_LEVEL),
        p1_impact=first_crossing(t, m["P1_smooth"], IMPACT_LEVEL),
        p1_peak=float(m["P1_smooth"].max()),
    )


REF = reference_numbers()


class MarinProbes:
    """Observer sampling H1-H4 (colour-function water height, ``sphnumba.probes``) and
    P1-P4 (wall and kernel pressure probes) in one pass over one copy of the fields.

    The water heights complete the kernel support with the floor's wall particles only
    (z < 0), so that the box's particles near H1 never read as water, and take the fluid
    volumes as m / rho0: the summation density falls at the free surface (to about
    0.77 rho0 in the top row at rest), and m / rho there would raise the surface by about
    0.2 dx. The pressures use the fluid's own volumes m / rho.
    """

    def __init__(self, dx: float):
        self.y = centre_line(dx)
        self.t: list[float] = []
        self.values: dict[str, list[float]] = {n: [] for n in
                                               HEIGHTS + PRESSURES + tuple(
                                                   f"{p}_kernel" for p in PRESSURES)}
        self._walls = None

    @staticmethod
    def _near(pos: np.ndarray, y: float, reach: float) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the particles within ``reach`` [m] (across and along the tank) of a
        height probe's line, and of those within ``reach`` of the box face's sensors.
        Particles farther away have no weight in any probe, so the probes read the same
        from these subsets (one pass over the fields instead of one per probe)."""
        across = np.abs(pos[1] - y) < reach
        line = np.zeros(pos.shape[1], dtype=bool)
        for x in HEIGHT_PROBES.values():
            line |= np.abs(pos[0] - x) < reach
        face = (np.abs(pos[0] - BOX_X[1]) < reach) & (pos[2] < max(PRESSURE_PROBES.values())
                                                      + reach)
        return np.flatnonzero(across & line), np.flatnonzero(across & face)

    def __call__(self, sim) -> None:
        sc = sim.scene
        f = sim.fluid
        reach = 1.01 * sc.support
        if self._walls is None:  # the walls never move: select their probe subsets once
            w = sim.wall_fields()
            lines, face = self._near(w["pos"], self.y, reach)
            floor = lines[w["pos"][2][lines] < 0.0]
            self._walls = dict(floor_pos=w["pos"][:, floor], floor_vol=w["vol"][floor],
                               face=face, face_pos=w["pos"][:, face])
            wall_p = w["p"]
        else:
            sim.solver.refresh_wall_pressure()
            wall_p = sim.walls.host("p")
        wl = self._walls
        face_p = wall_p[wl["face"]]
        pos = f.host("pos")
        lines, face = self._near(pos, self.y, reach)
        mass, p, rho = f.host("m"), f.host("p"), f.host("rho")
        self.t.append(float(sim.t))
        lpos, lvol_rest = pos[:, lines], mass[lines] / sc.fluid.rho0
        for name, x in HEIGHT_PROBES.items():
            self.values[name].append(water_height_at(lpos, lvol_rest, (x, self.y), sc.h, 0.0,
                                                     sc.kernel, wall_pos=wl["floor_pos"],
                                                     wall_vol=wl["floor_vol"]))
        points = np.array([[BOX_X[1], self.y, z] for z in PRESSURE_PROBES.values()]).T
        kernel_p = kernel_pressure_at_points(pos[:, face], p[face], mass[face] / rho[face],
                                             points, sc.h, sc.kernel)
        for k, name in enumerate(PRESSURES):
            # the box face at x = 0.8245 m: the normal from the water into the box is -x
            self.values[name].append(wall_pressure_at(wl["face_pos"], face_p, points[:, k],
                                                      (-1.0, 0.0, 0.0), sc.dx, sc.h))
            self.values[f"{name}_kernel"].append(float(kernel_p[k]))

    def series(self, name: str) -> np.ndarray:
        """The samples of probe ``name`` (H in m, P in Pa)."""
        return np.array(self.values[name])


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x)))


def run(dx: float, mode: str, sim_kw: dict, fluid: s.Fluid | None = None):
    """Run the MARIN dam break at spacing ``dx`` [m] to T_END[mode]; returns the
    CaseRun. ``fluid``: the water (None: the scene's, alpha = 0.02 also against the
    walls; ``benchmarks/wall_friction.py`` passes free-slip walls)."""
    extra = {} if fluid is None else {"fluid": fluid}
    scene = s.make_case("dam-break-obstacle-3d", dx=dx, **extra)
    kw = dict(sim_kw)
    if kw.get("solver") == "pcisph" and "max_dt" not in kw:
        kw["max_dt"] = PCISPH_MAX_DT_CFL * scene.h / (2.0 * math.sqrt(G * H))
    sim = s.Simulation(scene, **kw)
    probes = MarinProbes(dx)
    sim.add_observer(probes, every_time=SAMPLE)
    mass = float(sim.fluid.host("m").sum())
    wall_time = timed_run(sim, T_END[mode])
    t = np.array(probes.t)
    m = measured()
    metrics: dict[str, float] = {}
    series: dict[str, dict[str, list[float]]] = {}
    for name in HEIGHTS:
        h = probes.series(name)
        metrics[f"{name.lower()}_rms"] = _rms((h - np.interp(t, m["t"], m[name])) / H)
        series[name] = {"x": t.tolist(), "y": h.tolist()}
    smooth = {}
    for name in PRESSURES:
        exp = np.interp(t, m["t"], m[f"{name}_smooth"])
        smooth[name] = moving_average(t, probes.series(name), SMOOTH)
        kernel = moving_average(t, probes.series(f"{name}_kernel"), SMOOTH)
        metrics[f"{name.lower()}_rms"] = _rms((smooth[name] - exp) / P_SCALE)
        metrics[f"{name.lower()}_kernel_rms"] = _rms((kernel - exp) / P_SCALE)
        series[name] = {"x": t.tolist(), "y": smooth[name].tolist()}
    metrics["h_rms"] = float(np.mean([metrics[f"{n.lower()}_rms"] for n in HEIGHTS]))
    metrics["p_rms"] = float(np.mean([metrics[f"{n.lower()}_rms"] for n in PRESSURES]))
    metrics["p_kernel_rms"] = float(np.mean([metrics[f"{n.lower()}_kernel_rms"]
                                             for n in PRESSURES]))
    metrics["h3_arrival_err"] = (first_crossing(t, probes.series("H3"), ARRIVAL_LEVEL)
                                 - REF["h3_arrival"])
    metrics["p1_impact_err"] = first_crossing(t, smooth["P1"], IMPACT_LEVEL) - REF["p1_impact"]
    metrics["p1_peak"] = float(smooth["P1"].max()) / P_SCALE
    metrics["mass_out"] = sim.outflow.mass_removed / mass
    return finish(sim, metrics, series, wall_time)


def _refs(name: str):
    key = f"{name}_smooth" if name in PRESSURES else name
    label = "MARIN experiment" + (f", moving average over {SMOOTH} s" if name in PRESSURES
                                  else "")

    def refs() -> list[Series]:
        m = measured()
        return [Series(label, tuple(m["t"]), tuple(m[key]), line=True)]

    return refs


def _metrics() -> tuple[Metric, ...]:
    tol = REF["tol"]
    out = [
        Metric("h_rms", "water heights H1-H4, mean RMS(sim - exp) / H",
               tolerance=REF["h_tol"], min_resolution=RESOLVED,
               basis=f"the record itself: the RMS change of each height when the time origin "
                     f"moves by {TIME_ORIGIN:.3f} s (0.2 in t*), plus its fluctuation about "
                     f"its {SMOOTH} s moving average; mean over H1-H4"),
        Metric("p_rms", "pressures P1-P4 (moving averages), mean RMS(sim - exp) / (rho0 g H)",
               tolerance=REF["p_tol"], min_resolution=RESOLVED,
               basis=f"the record itself: the RMS change of each smoothed pressure when the "
                     f"time origin moves by {TIME_ORIGIN:.3f} s (0.2 in t*), plus the "
                     "sensor's offset at rest; mean over P1-P4"),
        Metric("h3_arrival_err", f"arrival at H3 (h >= {ARRIVAL_LEVEL:.4f} m), sim - exp",
               unit="s", tolerance=TIME_ORIGIN, min_resolution=RESOLVED,
               basis="the time-origin uncertainty, 0.2 in t* = t sqrt(g/H)"),
        Metric("p1_impact_err", f"first impact at P1 (p >= {IMPACT_LEVEL:.0f} Pa), sim - exp",
               unit="s", tolerance=TIME_ORIGIN, min_resolution=RESOLVED,
               basis="the time-origin uncertainty, 0.2 in t* = t sqrt(g/H)"),
        Metric("p_kernel_rms", "pressures P1-P4 from the kernel probe, mean RMS / (rho0 g H)"),
    ]
    for name in HEIGHTS:
        out.append(Metric(f"{name.lower()}_rms",
                          f"{name} (x = {HEIGHT_PROBES[name]} m), RMS(sim - exp) / H "
                          f"(record's own bound {tol[name]:.4f})"))
    for name in PRESSURES:
        out.append(Metric(f"{name.lower()}_rms",
                          f"{name} (z = {PRESSURE_PROBES[name]} m), RMS(sim - exp) / (rho0 g H) "
                          f"(record's own bound {tol[name]:.4f})"))
    out.append(Metric("p1_peak", f"P1 peak of the moving average / (rho0 g H) (experiment "
                                 f"{REF['p1_peak'] / P_SCALE:.2f})", error=False))
    out.append(Metric("mass_out", "mass splashed out of the open tank (removed at the "
                                  "domain's edge) / the water's mass", error=False))
    return tuple(out)


def _plots() -> tuple[Plot, ...]:
    out = []
    for name, x in HEIGHT_PROBES.items():
        out.append(Plot(name, f"water height {name} at x = {x} m", "t [s]", "h [m]",
                        _refs(name), ylim=(-0.02, 0.65)))
    for name, z in PRESSURE_PROBES.items():
        out.append(Plot(name, f"pressure {name} on the box at z = {z} m, moving average over "
                              f"{SMOOTH} s", "t [s]", "p [Pa]", _refs(name),
                        ylim=(-1500.0, 12000.0)))
    return tuple(out)


_TOL = REF["tol"]
DESCRIPTION = f"""\
The MARIN dam break with a box (Kleefsman et al. 2005, SPHERIC test 2), compared with
the measured time series (one experiment, sampled every 1 ms; `{DATA}`, provenance in
its header). Water {WATER_DEPTH} m deep and 1.228 m long at the far end of an open tank
3.22 x 1 x 1 m runs onto a box 0.161 x 0.403 x 0.161 m on the floor (x from {BOX_X[0]}
to {BOX_X[1]} m, centred across the tank). The box is a `Scene.add_obstacle` block of
wall particles (the tank walls' boundary model, one-way coupled). WCSPH with
alpha = 0.02 (also against the walls) as in the 2D dam breaks, c0 = 10 x 2 sqrt(g H)
(Ritter's front speed), adaptive time step for every solver; PCISPH with
max_dt = {PCISPH_MAX_DT_CFL} h / (2 sqrt(g H)) (with the default 10 ms its first step
blew the water up). The tank is open at the top: water that splashes over its walls
leaves the domain and is removed (`Scene(outflow=True)`, `sphnumba.outflow`); the report
gives the mass that left. The tank's sides and the water block are rounded to whole
spacings (the depth is exact: 0.55 m / dx is whole at every resolution). Quick runs stop at
{T_END['quick']} s (the impact on the box, the first arrivals at H2 and H3), full runs
at {T_END['full']} s as the benchmark asks.

- H1-H4 at x = {', '.join(str(v) for v in HEIGHT_PROBES.values())} m on the centre
  line (H4 stands in the reservoir): the colour-function height of `sphnumba.probes`
  (where the kernel sum of the fluid, volumes m / rho0, and the floor first drops below
  1/2), every {SAMPLE} s, against the record interpolated to the same times;
- P1-P4 on the box face the water hits (x = {BOX_X[1]} m, centre line) at
  z = {', '.join(str(v) for v in PRESSURE_PROBES.values())} m: the wall pressure probe
  (mean Adami pressure of the box's first particle row within h of the sensor) and,
  reported, the kernel probe; simulated and measured pressures are both compared as
  moving averages over {SMOOTH} s (the raw signals carry acoustic spikes);
- arrival at H3: first h >= {ARRIVAL_LEVEL:.4f} m (experiment {REF['h3_arrival']:.3f} s);
  first impact at P1: first averaged p >= {IMPACT_LEVEL:.0f} Pa (experiment
  {REF['p1_impact']:.3f} s).

RMS errors run over the whole simulated time, heights over H, pressures over
rho0 g H = {P_SCALE:.0f} Pa. Tolerances come from the record itself: the experiment's
time origin (the door's release) is uncertain by {TIME_ORIGIN:.3f} s (0.2 in
t* = t sqrt(g/H), as for the project's other dam breaks), the tolerance of the arrival
and impact times. Moving the record by that much changes it, over 6 s, by an RMS of
{', '.join(f'{n} {_TOL[n]:.3f}' for n in HEIGHTS)} (heights, with the record's own
fluctuation about its {SMOOTH} s moving average added) and
{', '.join(f'{n} {_TOL[n]:.3f}' for n in PRESSURES)} (averaged pressures, with the
sensor's offset at rest added); their means, {REF['h_tol']:.4f} and {REF['p_tol']:.4f},
are the tolerances of the mean RMS errors. They are checked for full runs from
H/dx = {RESOLVED} on; the quick resolutions (the box 2 particles high) are reported
unchecked.
"""

CASES = (
    Case(
        name="dam-break-obstacle-3d",
        title="Dam break 3D onto a box: water heights and box pressures (Kleefsman 2005)",
        reference=("K. M. T. Kleefsman et al., J. Comput. Phys. 206 (2005) 363-393; the MARIN "
                   "measurements of SPHERIC test 2 (as shipped by AQUAgpusph)"),
        description=DESCRIPTION,
        length_name="H",
        length=H,
        resolutions={"quick": (6, 7, 8), "full": (20, 30, 40)},
        run=run,
        metrics=_metrics(),
        primary="h_rms",
        plots=_plots(),
    ),
)
