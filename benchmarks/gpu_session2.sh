#!/usr/bin/env bash
# Second GPU call of session 2: the implicit solvers' GPU tests, the solver benchmark,
# the thesis's scene 03 table and the CPU = GPU diagnosis. Writes under $OUT.
set -uo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-gpu-out}
mkdir -p "$OUT"
python -m pip install --no-deps --no-build-isolation -q -e . >/dev/null 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv > "$OUT/versions.txt"
timeout 120 python -m pytest -q -m "cuda or gpu" tests/test_cuda_backend.py \
  -k "implicit or fifty" --tb=line -rA > "$OUT/gpu_tests.txt" 2>&1
tail -12 "$OUT/gpu_tests.txt"
timeout 90 python -m sphnumba.cli bench --case dam-break-3d --sizes 1e6 \
  --solver iisph pcisph wcsph --backend cuda --steps 10 \
  --json "$OUT/bench_solvers_cuda.json" > "$OUT/bench_solvers.txt" 2>&1
tail -6 "$OUT/bench_solvers.txt"
timeout 100 python -m sphnumba.cli bench --tables --scenes 3 --solver wcsph iisph \
  --backend cuda --steps 20 --out "$OUT" > "$OUT/tables.txt" 2>&1
tail -4 "$OUT/tables.txt"
timeout 60 python benchmarks/gpu_implicit_diag.py 0.01 > "$OUT/diag.txt" 2>&1
tail -8 "$OUT/diag.txt"
