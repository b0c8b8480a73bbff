"""The build users run gives the test suite's build's results bit for bit.

The suite compiles the CPU loops serially (``SPHNUMBA_CPU_PARALLEL=0``) and the physics
formulas as calls (``SPHNUMBA_INLINE=0``), both set in conftest.py: compiling is most of
its time, and each switch cuts it. Users run parallel loops with the formulas inlined.
Each loop body writes only its own particle, the only reductions across particles are
maxima and counts, and nothing is compiled with fast-math (so no contraction across an
inlined call), so both builds must give the same bits; this test runs a few steps of two
solvers in a subprocess with the users' build (parallel loops on two threads, formulas
inlined) and compares with the same steps here."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import sphnumba as s
from sphnumba import cpu
from sphnumba._jit import inline_option

ROOT = Path(__file__).resolve().parents[1]
STEPS = 6

VISCOUS = {"alpha": 0.02, "nu": 1e-4, "wall_nu": 1e-4}
#: (case, dx, Fluid keywords, Simulation keywords): WCSPH with Shepard density and IISPH
#: on its neighbour lists, with viscous no-slip walls. Each configuration costs its
#: compile twice (a 3D PCISPH one added 50 s), so not every variant: every body has the
#: same form (it gathers from neighbours and writes its own particle)
CONFIGS = [
    ("dam-break-2d", 0.05, VISCOUS, {"solver": "wcsph", "density": "shepard"}),
    ("dam-break-2d", 0.05, VISCOUS, {"solver": "iisph"}),
]

SCRIPT = """
import json, sys
import numpy as np
import sphnumba as s
from sphnumba import cpu
from sphnumba._jit import inline_option
assert cpu._OPTS["parallel"] and inline_option() == "always", cpu._OPTS
configs, steps, out = json.loads(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
arrays = {}
for k, (case, dx, water, kw) in enumerate(configs):
    sim = s.Simulation(s.make_case(case, dx=dx, fluid=s.Fluid(**water)), **kw)
    for _ in range(steps):
        sim.step()
    for name, v in sim.fields().items():
        arrays[f"{k}/{name}"] = v
np.savez(out, **arrays)
"""


def _suite_fields(case, dx, water, kw):
    sim = s.Simulation(s.make_case(case, dx=dx, fluid=s.Fluid(**water)), **kw)
    for _ in range(STEPS):
        sim.step()
    return sim.fields()


@pytest.mark.slow
def test_the_users_build_equals_the_suites_build_bit_for_bit(tmp_path):
    if cpu._OPTS["parallel"] and inline_option() == "always":
        pytest.skip("this run is the users' build already (SPHNUMBA_CPU_PARALLEL=1, "
                    "SPHNUMBA_INLINE=1)")
    out = tmp_path / "parallel.npz"
    env = dict(os.environ, SPHNUMBA_CPU_PARALLEL="1", SPHNUMBA_INLINE="1",
               NUMBA_NUM_THREADS="2", PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(CONFIGS), str(STEPS),
                           str(out)], env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    par = np.load(out)
    for k, (case, dx, water, kw) in enumerate(CONFIGS):
        ser = _suite_fields(case, dx, water, kw)
        for name in ("pos", "vel", "rho", "p", "id"):
            a, b = ser[name], par[f"{k}/{name}"]
            assert a.dtype == b.dtype and a.shape == b.shape
            assert a.tobytes() == b.tobytes(), f"{case} {kw}: {name} differs"


def test_the_parallel_switch_is_checked(monkeypatch):
    from sphnumba._jit import cpu_kernel_options

    monkeypatch.setenv("SPHNUMBA_CPU_PARALLEL", "yes")
    with pytest.raises(ValueError, match="SPHNUMBA_CPU_PARALLEL='yes': use 1"):
        cpu_kernel_options()
    monkeypatch.setenv("SPHNUMBA_CPU_PARALLEL", "1")
    assert cpu_kernel_options()["parallel"] is True


def test_the_inline_switch_is_checked(monkeypatch):
    monkeypatch.setenv("SPHNUMBA_INLINE", "never")
    with pytest.raises(ValueError, match="SPHNUMBA_INLINE='never': use 1"):
        inline_option()
    monkeypatch.setenv("SPHNUMBA_INLINE", "0")
    assert inline_option() == "never"
    monkeypatch.delenv("SPHNUMBA_INLINE")
    assert inline_option() == "always"
