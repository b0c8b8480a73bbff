"""Regenerate the shipped meshes (run from this folder: ``python generate.py``).

sphere.obj: unit-diameter sphere centred at the origin, 48 x 48 (theta x phi) facets;
cube.obj: unit cube centred at the origin, two triangles per face;
plate.obj: plate 1 x 1 m, 0.01 m thick, centred at the origin (scale its z to the
thickness you need); circle.vtk: 2D unit-diameter circle, 128 segments;
square.vtk: 2D unit square centred at the origin.
"""

import warnings

import meshio
import numpy as np
import pyvista as pv


def _write(name: str, points, cells) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        meshio.write(name, meshio.Mesh(np.asarray(points, float), cells))


def _surface(name: str, m: pv.PolyData) -> None:
    m = m.triangulate().clean()
    _write(name, m.points, [("triangle", m.faces.reshape(-1, 4)[:, 1:])])


def _loop(name: str, xy: np.ndarray) -> None:
    n = len(xy)
    seg = np.stack([np.arange(n), (np.arange(n) + 1) % n], axis=1)
    _write(name, np.hstack([xy, np.zeros((n, 1))]), [("line", seg)])


if __name__ == "__main__":
    _surface("sphere.obj", pv.Sphere(radius=0.5, theta_resolution=48, phi_resolution=48))
    _surface("cube.obj", pv.Cube())
    _surface("plate.obj", pv.Cube(x_length=1.0, y_length=1.0, z_length=0.01))
    th = np.linspace(0.0, 2 * np.pi, 129)[:-1]
    _loop("circle.vtk", 0.5 * np.stack([np.cos(th), np.sin(th)], axis=1))
    _loop("square.vtk", np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]))
