"""The compensated drift (``Simulation(compensated=True)``, Kahan 1965): in float32 the
positions are the exact sum of the drifts rounded once, where the plain update rounds
once per step; its residual follows sorts and restarts."""

import json

import h5py
import numpy as np
import pytest

import sphnumba as s
from sphnumba import cpu

STEPS = 4000


def _drift(compensated: bool, backend=cpu, steps: int = STEPS):
    """``steps`` steps of constant velocity from x = 0.7 m (ulp 6e-8 m) with a drift of
    1.3-13 ulp per step (a slow flow in float32): (float32 positions, their exact values
    in float64)."""
    n = 64
    v = np.linspace(1e-5, 1e-4, n)
    dt = np.float32(7.9e-3)
    pos = np.full((1, n), 0.7, np.float32)
    vel = v.astype(np.float32)[None, :]
    acc = np.zeros((1, n), np.float32)
    err = np.zeros((1, n if compensated else 0), np.float32)
    lo, hi = np.zeros(1, np.float32), np.full(1, 2.0, np.float32)
    stats = np.zeros(3, np.float32)
    d = [backend.asarray(a) for a in (pos, vel, acc, lo, hi, stats, err)]
    for _ in range(steps):
        backend.integrate(n, d[0], d[1], d[2], dt, d[3], d[4], d[5], d[6])
    exact = np.float64(pos[0, 0]) + steps * vel[0].astype(np.float64) * np.float64(dt)
    return backend.to_host(d[0])[0].astype(np.float64), exact


def test_compensated_float32_drift_stays_within_one_rounding_of_the_exact_sum():
    x, exact = _drift(True)
    ulp = np.spacing(np.float32(0.7))
    # the velocity and dt are float32 here too, so the exact sum is of their float32
    # values; one rounding of the total, half an ulp, plus the last residual's rounding
    assert np.abs(x - exact).max() <= ulp
    x_plain, _ = _drift(False)
    # the plain update rounds each step: its error grows with the steps (0.25 ulp per
    # step on average for a drift of a few ulp, most of it systematic per velocity)
    assert np.abs(x_plain - exact).max() > 50 * ulp


@pytest.mark.cuda
def test_cuda_compensated_drift_matches_the_cpu():
    from sphnumba import cuda as gpu

    x_cpu, exact = _drift(True, steps=10)  # few: the simulator runs a Python thread each
    x_gpu, _ = _drift(True, gpu, steps=10)
    assert np.abs(x_gpu - exact).max() <= np.spacing(np.float32(0.7))
    # the same arithmetic in the same order: the same bits, unless the device fuses
    # v dt + e into one rounding (at most one ulp apart then)
    assert np.abs(x_gpu - x_cpu).max() <= np.spacing(np.float32(0.7))


def _sim(**kw):
    return s.Simulation(s.make_case("dam-break-2d", dx=0.05), neighbours="linked_list",
                        reorder_every=3, **kw)


def test_compensation_is_off_unless_asked_for():
    a, b = _sim(dtype="float32", compensated=True), _sim(dtype="float32")
    assert a.compensated and "pos_err" in a.fluid.fields
    assert not b.compensated and "pos_err" not in b.fluid.fields
    assert "pos_err" not in a.fields()  # an internal field, not a result
    with pytest.raises(ValueError, match="compensated must be True, False or None"):
        _sim(compensated="yes")


def test_residual_follows_the_sort_and_stays_below_half_an_ulp():
    sim = _sim(dtype="float32", compensated=True)
    for _ in range(30):  # ten reorders
        sim.step()
    pos, err = sim.fluid.host("pos"), sim.fluid.host("pos_err")
    assert np.any(err != 0)
    # after the sorts each residual still belongs to its position: |e| <= ulp(x) / 2
    assert np.all(np.abs(err) <= np.spacing(np.abs(pos)) / 2)


def test_restart_restores_the_residual_and_steps_on_alike(tmp_path):
    sim = _sim(dtype="float32", compensated=True)
    for _ in range(5):
        sim.step()
    path = tmp_path / "mid.h5"
    sim.checkpoint(path)
    with h5py.File(path, "r") as f:  # the residual is part of the saved state
        assert "pos_err" in json.loads(f["fluid"].attrs["order"])
    b = s.Simulation.resume(path)
    assert b.compensated
    for name in ("pos", "pos_err"):
        assert b.fluid.host(name).tobytes() == sim.fluid.host(name).tobytes(), name
    for _ in range(5):
        sim.step()
        b.step()
    for name in ("pos", "pos_err", "vel"):
        assert b.fluid.host(name).tobytes() == sim.fluid.host(name).tobytes(), name
