"""PCISPH and IISPH: convergence to their tolerance, honest diagnostics, options,
the shared solver interface, and (slow) the hydrostatic tank and the dam break."""

import numpy as np
import pytest

import sphnumba as s
from sphnumba.solvers import SOLVERS
from sphnumba.solvers.incompressible import IncompressibleSolver

IMPLICIT = ("pcisph", "iisph")


def compressed_block(solver, squeeze=0.99, dt=2e-3, **options):
    """A 1 x 1 m block at rest without gravity, its spacing squeezed by ``squeeze``
    about the centre: density 1/squeeze^2 - 1 ~ 2 % above rho0 inside."""
    sc = s.Scene(dim=2, dx=0.05, gravity=(0, 0), domain=((-2, -2), (3, 3)), c0=20.0)
    sc.add_block(lo=(0, 0), hi=(1.0, 1.0), hydrostatic=False)
    sim = s.Simulation(sc, solver=solver, dt=dt, solver_options=options or None)
    pos = sim.fluid.host("pos")
    c = pos.mean(axis=1, keepdims=True)
    sim.fluid["pos"][:] = c + squeeze * (pos - c)
    sim.neigh.update(force=True)
    return sim


def summation_density(sim):
    sim.neigh.update(force=True)
    sim.solver.density_pass()
    return sim.fluid.host("rho")


@pytest.mark.parametrize("solver", IMPLICIT)
def test_converges_to_its_tolerance_on_a_compressed_block(solver):
    # ~2 % (IISPH) and ~6 % (PCISPH) compressed: both well outside their tolerances;
    # IISPH with its classic one-step source (relaxation 1), which must remove it all
    options = {"relaxation": 1.0} if solver == "iisph" else {}
    sim = compressed_block(solver, squeeze=0.99 if solver == "iisph" else 0.97, **options)
    tol = sim.solver.options["max_error"]
    rho = summation_density(sim)
    before = np.maximum(rho - 1000.0, 0).max() / 1000.0
    assert before > 5 * tol  # the block starts well outside the tolerance
    d = sim.step()
    assert d["converged"] and d["iterations"] > sim.solver.options["min_iterations"]
    assert d["error"] <= tol
    # the error the solver reports is that of the state it hands to the integrator:
    # the summation density at the new positions agrees (PCISPH predicts with exactly
    # that summation; IISPH with the linearised continuity equation, whose neglected
    # second-order term, ~ (2 % strain)^2 relative, allows 1.5 x)
    e = np.maximum(summation_density(sim) - 1000.0, 0) / 1000.0
    measured = e.mean() if solver == "iisph" else e.max()
    if solver == "pcisph":
        assert measured == pytest.approx(d["error"], rel=1e-6, abs=1e-9)
    else:
        assert measured <= 1.5 * tol


@pytest.mark.parametrize("relaxation", [0.3, 0.5])
def test_iisph_relaxed_source_removes_its_fraction_of_the_compression_per_step(relaxation):
    # Asai et al. 2012: a step removes the fraction gamma of the present density
    # deviation, so a block at rest 2 % compressed loses gamma of it in the first step;
    # later steps also carry the velocity the earlier ones gave, so the decay is at
    # least as fast as (1 - gamma)^k; the stop rule (compression + rate dt / gamma <=
    # max_error) holds at every step
    sim = compressed_block("iisph", squeeze=0.99, relaxation=relaxation)
    tol = sim.solver.options["max_error"]

    def compression():
        return (np.maximum(summation_density(sim) - 1000.0, 0) / 1000.0).mean()

    e0 = compression()
    k = int(np.ceil(np.log(tol / e0) / np.log(1 - relaxation)))
    history = []
    for _ in range(k):
        d = sim.step()
        assert d["converged"] and d["error"] <= tol
        history.append(compression())
    # the linearised continuity equation neglects terms of second order in the strain
    # (2 %): the first step within 10 % of (1 - gamma) e0
    assert abs(history[0] / ((1 - relaxation) * e0) - 1) < 0.1, (e0, history)
    for j, e in enumerate(history):
        assert e <= 1.1 * (1 - relaxation) ** (j + 1) * e0 + tol, (e0, history)
    # after k steps, (1 - gamma)^k e0 < tol: within the tolerance (1.5 x as above)
    assert history[-1] <= 1.5 * tol, (k, history)


@pytest.mark.parametrize("solver", IMPLICIT)
def test_unconverged_solve_says_so_and_never_returns_nan(solver):
    sim = compressed_block(solver, squeeze=0.97, max_iterations=2, min_iterations=1)
    d = sim.step()
    assert d["iterations"] == 2
    assert not d["converged"] and d["error"] > sim.solver.options["max_error"]
    assert sim.solver.unconverged_steps == 1
    f = sim.fields()
    assert all(np.all(np.isfinite(f[k])) for k in ("pos", "vel", "p"))


def test_iisph_warm_start_cuts_iterations():
    sc = s.make_case("hydrostatic-tank-2d", dx=0.05)

    def iterations(warm):
        sim = s.Simulation(sc, solver="iisph", dt=2e-3,
                           solver_options={"warm_start": warm, "max_error": 1e-4})
        return [sim.step()["iterations"] for _ in range(6)]

    cold, warm = iterations(0.0), iterations(0.5)
    # the pressure that holds the column changes little from step to step: starting
    # from half of the last one must save iterations once there is a last one
    assert sum(warm[1:]) < 0.8 * sum(cold[1:]), (cold, warm)


def test_iisph_chebyshev_acceleration_cuts_sweeps_and_keeps_the_tank_at_rest():
    sc = s.make_case("hydrostatic-tank-2d", dx=0.05)

    def run(rho):
        sim = s.Simulation(sc, solver="iisph", solver_options={"chebyshev": rho})
        its = []
        while sim.t < 0.5:
            d = sim.step()
            assert d["converged"], d
            its.append(d["iterations"])
        vel = sim.fields()["vel"]
        return sum(its), float(np.sqrt((vel**2).sum(axis=0)).max())

    jacobi, v_jacobi = run(None)
    cheb, v_cheb = run(0.95)
    # the column's smooth pressure mode decays like rho^k under Jacobi (rho ~ 0.99 at
    # H/dx = 20) and, with the acceleration, about like (rho / (1 + sqrt(1 - rho^2)))^k:
    # measured 3.2 x fewer sweeps over the first second; at least 2 x
    assert cheb < 0.5 * jacobi, (jacobi, cheb)
    # both converge to the same tolerance every step, and the tank stays as still:
    # the fastest particle within 20 % of plain Jacobi's (0.04 m/s here, noise at rest)
    assert v_cheb < 1.2 * v_jacobi + 1e-3, (v_jacobi, v_cheb)


@pytest.mark.parametrize("solver", IMPLICIT)
def test_time_step_follows_the_flow_speed_not_c0(solver):
    sc = s.make_case("dam-break-2d", dx=0.05)
    w = s.Simulation(sc, solver="wcsph")
    sim = s.Simulation(sc, solver=solver)
    sim.run(0.05)
    d = sim.diagnostics
    # limit: cfl h / |v|max, the force limit, the viscous limit, the pressure limit and
    # max_dt; never c0
    # the start's hydrostatic head: rho0 g times the column's height 2a = 1 m (its lattice
    # spans 2a - dx between the first and last row centres, plus one spacing)
    assert sim.solver.p_head == pytest.approx(1000.0 * 9.81 * 1.0, rel=1e-9)
    limit = min(sim.max_dt, sim.cfl * sc.h / max(d["vmax"], 1e-12),
                sim.force_cfl * np.sqrt(sc.h / d["amax"]),
                0.125 * sc.h**2 / sim.solver.effective_viscosity(),
                sim.solver.options["pressure_cfl"] * sc.h / np.sqrt(sim.solver.p_head / 1000.0))
    assert sim.dt == pytest.approx(limit, rel=1e-12)
    assert sim.dt > 5 * w.dt


@pytest.mark.parametrize(
    "solver,options,match",
    [("iisph", {"omega": 1.5}, "omega"), ("iisph", {"max_error": 0}, "max_error"),
     ("iisph", {"chebyshev": 1.0}, "chebyshev"), ("iisph", {"chebyshev": True}, "chebyshev"),
     ("pcisph", {"max_iterations": 0}, "max_iterations"),
     ("pcisph", {"min_iterations": 9, "max_iterations": 3}, "min_iterations"),
     ("pcisph", {"omega": 0.5}, "no option"), ("wcsph", {"max_error": 0.01}, "no option"),
     ("iisph", {"max_iterations": 2.5}, "integer"), ("iisph", {"relaxation": 0}, "relaxation"),
     ("iisph", {"relaxation": 1.5}, "relaxation"), ("pcisph", {"relaxation": 0.3}, "no option"),
     ("pcisph", {"pressure_cfl": 0}, "pressure_cfl"), ("iisph", {"pressure_cfl": 3.0},
                                                        "pressure_cfl"),
     ("iisph", {"pressure_cfl": True}, "pressure_cfl"),
     ("pcisph", {"walls": "mirror"}, "walls"), ("iisph", {"walls": "adami"}, "no option")])
def test_bad_solver_options_are_refused_before_work(solver, options, match):
    sc = s.make_case("hydrostatic-tank-2d", dx=0.1)
    with pytest.raises(ValueError, match=match):
        s.Simulation(sc, solver=solver, solver_options=options)


def test_solvers_share_one_interface():
    assert set(IMPLICIT) <= set(SOLVERS)
    for name in IMPLICIT:
        cls = SOLVERS[name]
        assert issubclass(cls, IncompressibleSolver)
        # each adds only its pressure part: of the shared steps (density, non-pressure
        # forces, the step, integration, time step) it overrides none but the pressure
        # pieces; helpers of its own pressure solve (IISPH's ``sweep``) are new names
        own = {k for k, v in vars(cls).items() if callable(v) and not k.startswith("__")}
        shared = {k for base in IncompressibleSolver.__mro__ for k, v in vars(base).items()
                  if callable(v) and not k.startswith("__")}
        assert "solve_pressure" in own
        assert own & shared <= {"solve_pressure", "validate_options", "pressure_acceleration",
                                "state_dict", "load_state_dict"}, own & shared


def test_diagnostics_reach_observers_the_file_and_the_progress_bar(tmp_path):
    import io

    from sphnumba.progress import ProgressBar

    sc = s.make_case("dam-break-2d", dx=0.05)
    sim = s.Simulation(sc, solver="iisph")
    seen = []
    sim.add_observer(lambda sim: seen.append(dict(sim.diagnostics)), every_steps=1)
    path = tmp_path / "run.h5"
    sim.add_observer(s.HDF5Writer(path), every_time=0.02)
    buf = io.StringIO()
    sim.run(0.05, progress=ProgressBar(stream=buf, interval=0.0))
    assert all("iterations" in d and "error" in d for d in seen[1:])
    steps = s.load(path).step_diagnostics()
    n = len(steps["step"])
    assert n == sim.step_count or n == s.load(path).steps[-1]
    np.testing.assert_array_equal(steps["step"], np.arange(1, n + 1))
    assert np.all(steps["iterations"] >= sim.solver.options["min_iterations"])
    assert np.all(steps["error"] <= sim.solver.options["max_error"])
    assert "it " in buf.getvalue() and "err " in buf.getvalue()


@pytest.mark.slow
@pytest.mark.parametrize("solver", IMPLICIT)
def test_hydrostatic_tank_2d_bottom_pressure(solver):
    from validation.hydrostatic import run_hydrostatic

    r = run_hydrostatic(2, dx=0.025, t_end=2.0, window=0.5, solver=solver, backend="cpu")
    # H/dx = 40: the floor carries the weight of the column within 1 % (the pressure
    # the floor reads, time-averaged); the fit of the noisier interior profile within 2 %
    assert abs(r["p_floor"] / r["p_bottom_ref"] - 1) < 0.01, r
    assert abs(r["p_bottom"] / r["p_bottom_ref"] - 1) < 0.02, r
    # the density error each solver controls, from the summation density of the frames
    if solver == "iisph":
        assert r["density_err_mean"] <= 1e-3, r
    else:
        assert r["density_err_max"] <= 1e-2, r


@pytest.mark.slow
@pytest.mark.parametrize("setting", [{"dt": 1.4e-3}, {"dtype": np.float32}],
                         ids=["dt-1.4ms", "float32"])
def test_iisph_tank_comes_to_rest_at_small_steps_and_in_float32(setting):
    # the settings at which the unrelaxed source with plain wall mirroring bounced
    # (kinetic energy 1-5 J, floor -37 % .. +28 %): the tank must come to rest and hold
    from validation.hydrostatic import run_hydrostatic

    r = run_hydrostatic(2, dx=0.025, t_end=2.0, window=0.5, solver="iisph", backend="cpu",
                        **setting)
    assert abs(r["p_floor"] / r["p_bottom_ref"] - 1) < 0.01, r
    assert abs(r["p_bottom"] / r["p_bottom_ref"] - 1) < 0.02, r
    # at rest: rms speed below 0.1 % of the gravity-wave speed sqrt(g H) of the column
    # (1000 kg of water per metre of width: ke < 0.5 * 1000 * (1e-3 sqrt(g))^2)
    assert r["ke"] < 0.5 * 1000.0 * (1e-3 * np.sqrt(9.81)) ** 2, r
    assert r["density_err_mean"] <= 1e-3 * (1 + 1e-3), r


@pytest.mark.slow
@pytest.mark.parametrize("solver", IMPLICIT)
def test_dam_break_2d_front_against_martin_moyce(solver):
    from sphnumba.validation.cases.dam_break import FRONT_SCATTER, HEIGHT_TOL
    from validation.dam_break import run_dam_break

    r = run_dam_break(dx=0.02, solver=solver, backend="cpu")  # a/dx = 25
    # the same bounds as WCSPH's (tests/test_validation.py): the front's shape within the
    # scatter of the data's digitisations after its time shift, the shift positive (the
    # simulation ahead of the gate's release) and at most 0.3 in T
    assert r["front_shape_rel_dev"] <= FRONT_SCATTER, r
    assert 0.0 < r["front_time_shift"] <= 0.3, r
    assert r["height_mean_rel_dev"] <= HEIGHT_TOL, r


def _deep_column(**options):
    """A narrow 2D column 1 m deep at rest, H/dx = 80, 12 particles across."""
    from sphnumba.scene.cases import deep_column

    return s.Simulation(deep_column(80), solver="iisph", solver_options=options or None)


def _floor_and_energy(sim, t_end, window):
    """(floor-row pressure over rho0 g (H - dx/2), largest kinetic energy over the column's
    potential energy m g H / 2), both over the last ``window`` seconds to ``t_end``."""
    m = sim.fluid.host("m")
    floor, ke = [], []
    while sim.t < t_end:
        sim.step()
        if sim.t > t_end - window:
            y, p, v = sim.fluid.host("pos")[1], sim.fluid.host("p"), sim.fluid.host("vel")
            floor.append(p[y < sim.scene.dx].mean())
            ke.append(0.5 * (m * (v**2).sum(axis=0)).sum())
    weight = 1000.0 * 9.81 * (1.0 - 0.5 * sim.scene.dx)
    return np.mean(floor) / weight, max(ke) / (m.sum() * 9.81 * 0.5)


@pytest.mark.slow
def test_deep_column_stays_at_rest_under_the_pressure_time_step_limit():
    # the velocity and force limits allow dt = 10 ms here (dt sqrt(g H) / h = 1.9), at
    # which the column rings and blows up within 12 steps: its kinetic energy reaches
    # 2.8 x the potential energy the column could release (measured over 0.2 s)
    _, energy = _floor_and_energy(_deep_column(pressure_cfl=None), 0.2, 0.2)
    assert energy > 0.1, energy
    # with the pressure limit (dt = 0.5 h / sqrt(g H) = 2.6 ms) it settles from the start
    # at p = 0: over 0.4-0.6 s the floor carries the column's weight within 2 % (the
    # tolerance of the fitted bottom pressure in the tank test) and the motion left holds
    # less than 0.1 % of the potential energy (measured 0.989 and 3e-5)
    sim = _deep_column()
    floor, energy = _floor_and_energy(sim, 0.6, 0.2)
    assert abs(floor - 1) < 0.02, floor
    assert energy < 1e-3, energy
    # and every step meets IISPH's 0.1 % mean compression: the start from p = 0 needs 142
    # sweeps in its fourth step, more than the 100 the default allowed before session 11
    log = sim.step_log.since(0)
    error, sweeps = log[:, 4], log[:, 3]
    assert error.max() <= 1e-3 * (1 + 1e-9), (error.max(), sweeps.max())


def test_pressure_limit_switches_off_with_none_or_false():
    sc = s.make_case("hydrostatic-tank-2d", dx=0.1)
    on = s.Simulation(sc, solver="iisph")
    # switched off (None, or false from a scene file), the step is never shorter
    for off in (None, False):
        sim = s.Simulation(sc, solver="iisph", solver_options={"pressure_cfl": off})
        assert sim.solver.options["pressure_cfl"] is None
        assert sim.solver.time_step(0.0, 0.0) >= on.solver.time_step(0.0, 0.0)
    # a tight limit sets the step: pressure_cfl h / sqrt(g D0), D0 = 1 m (the lattice's
    # rows at 0.05 .. 0.95 m plus one spacing)
    tight = s.Simulation(sc, solver="iisph", solver_options={"pressure_cfl": 0.01})
    limit = 0.01 * sc.h / np.sqrt(9.81 * 1.0)
    assert tight.solver.time_step(0.0, 0.0) == pytest.approx(limit, rel=1e-12)


def test_pcisph_halves_a_step_whose_solve_misses_the_tolerance():
    """A step whose solve misses max_error is solved again at dt / 2 (``halvings``
    times at most): the step then meets the tolerance unless it used every halving,
    and the time advanced is the halved step. The dam break at cfl 1 with 5
    iterations a step misses 1 % in most steps without it."""

    def run(halvings):
        sim = s.Simulation(s.make_case("dam-break-2d", dx=0.05), solver="pcisph", cfl=1.0,
                           solver_options={"max_iterations": 5, "halvings": halvings})
        rows = []
        while sim.t < 0.6:
            t0 = sim.t
            d = sim.step()
            rows.append((d["dt"], sim.t - t0, d["halvings"], d["error"]))
        return np.array(rows)

    plain, halved = run(0), run(2)
    assert (plain[:, 2] == 0).all()
    assert (plain[:, 3] > 1e-2).sum() > len(plain) // 2  # the case is hard enough
    for r in (plain, halved):
        np.testing.assert_allclose(r[:, 1], r[:, 0], rtol=1e-12)  # dt is what was advanced
    missed = halved[:, 3] > 1e-2
    assert (halved[missed, 2] == 2).all()  # a step misses only after both halvings
    assert missed.sum() <= 0.1 * (plain[:, 3] > 1e-2).sum()


def test_halvings_must_be_a_small_count():
    sc = s.make_case("dam-break-2d", dx=0.1)
    for bad in (-1, 1.5, True, 11):
        with pytest.raises(ValueError, match="halvings"):
            s.Simulation(sc, solver="pcisph", solver_options={"halvings": bad})
