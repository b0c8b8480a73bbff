"""Speed of the surface sampling of mesh solids: samples per second on a fine sphere.

    python benchmarks/sampling_speed.py [dx]
"""

from __future__ import annotations

import sys
import time

import pyvista as pv

from sphnumba.scene.sampling import sample_surface


def main() -> None:
    dx = float(sys.argv[1]) if len(sys.argv) > 1 else 0.0125
    m = pv.Sphere(radius=1.0, theta_resolution=160, phi_resolution=160)
    faces = m.faces.reshape(-1, 4)[:, 1:]
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        s = sample_surface(m.points, faces, dx)
        times.append(time.perf_counter() - t0)
    times.sort()
    print(f"{len(s)} samples, {faces.shape[0]} triangles, dx = {dx} m: median "
          f"{times[1]:.2f} s (first run, with compilation: {max(times):.2f} s)")


if __name__ == "__main__":
    main()
