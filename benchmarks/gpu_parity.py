"""One WCSPH step on the CPU (float32) and on CUDA (float32) from the same state:
prints the largest relative differences per field (expected: float32 rounding)."""

import sys

import numpy as np

import sphnumba as s


def main(case: str = "hydrostatic-tank-2d", dx: float = 0.02, steps: int = 1) -> None:
    sc = s.make_case(case, dx=dx)
    a = s.Simulation(sc, backend="cpu", dtype="float32")
    b = s.Simulation(sc, backend="cuda", dtype="float32")
    for _ in range(steps):
        a.step()
        b.step()
    fa, fb = a.fields(), b.fields()
    print(f"{case} dx={dx} n={a.n_fluid}+{a.n_wall} steps={steps}")
    for k in ("pos", "vel", "rho", "p"):
        scale = np.max(np.abs(fa[k])) or 1.0
        print(f"  {k}: max |cpu - gpu| / max|cpu| = {np.max(np.abs(fa[k] - fb[k])) / scale:.3e}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "hydrostatic-tank-2d",
         float(sys.argv[2]) if len(sys.argv) > 2 else 0.02,
         int(sys.argv[3]) if len(sys.argv) > 3 else 1)
