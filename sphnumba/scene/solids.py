"""Static rigid solids from mesh files: placement, boundary particles and their volumes.

A solid's surface (``sphnumba.scene.mesh``) is scaled, rotated and translated into the
scene, then sampled at the fluid spacing dx (``sphnumba.scene.sampling``) into ONE layer
of boundary particles lying on the surface. Since one layer does not fill the kernel
support the way the lattice walls of a tank do, each sample gets the Akinci et al.
(2012, ACM Trans. Graph. 31:62, eq. 4) volume V_b = 1 / sum_k W_bk over every boundary
particle k near it (its own solid, other solids, tank walls), with W normalised on the
particle lattice as the simulation does by default, so that a sample inside a full
lattice would get exactly dx^d, the volume of a tank wall particle.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .mesh import SurfaceMesh, read_mesh
from .sampling import sample_outline, sample_surface


@dataclass(frozen=True)
class Solid:
    """A static solid placed in the scene from a mesh file.

    mesh: path of the file (any format meshio reads; 2D scenes: a polyline or a planar
    triangle mesh in the x-y plane); each vertex x becomes R (scale * x) + translate, with
    translate [m] and scale [m per file unit] per axis, and R the rotation by rotate =
    (rx, ry, rz) degrees about x, then y, then z (fixed axes; 2D: about z only).
    feature_angle [deg]: edges sharper than this get a row of samples of their own.
    """

    mesh: str
    translate: tuple[float, ...] = ()
    scale: tuple[float, ...] = ()
    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str | None = None
    feature_angle: float = 30.0


_CACHE: dict = {}


def load_surface(path: str, dim: int) -> SurfaceMesh:
    """``read_mesh(path, dim)``, cached while the file is unchanged."""
    st = os.stat(path) if os.path.exists(path) else None
    key = (os.path.abspath(path), dim, st.st_mtime_ns if st else None, st.st_size if st else None)
    if st is None or key not in _CACHE:
        _CACHE[key] = read_mesh(path, dim)
    return _CACHE[key]


def rotation_matrix(rotate: tuple[float, float, float]) -> np.ndarray:
    """R = Rz Ry Rx for angles (rx, ry, rz) [deg]: about x first, then y, then z."""
    rx, ry, rz = (math.radians(a) for a in rotate)
    cx, sx, cy, sy, cz, sz = (math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry),
                              math.cos(rz), math.sin(rz))
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def placed_points(solid: Solid, dim: int) -> tuple[np.ndarray, SurfaceMesh]:
    """The solid's vertices in the scene, (n, dim) [m], and its checked mesh."""
    surf = load_surface(solid.mesh, dim)
    p = surf.points * np.asarray(solid.scale)[None, :]
    R = rotation_matrix(solid.rotate)[:dim, :dim]
    return p @ R.T + np.asarray(solid.translate)[None, :], surf


def solid_bounds(solid: Solid, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Corners of the box around the placed solid [m]."""
    p, surf = placed_points(solid, dim)
    used = p[np.unique(surf.cells)]
    return used.min(axis=0), used.max(axis=0)


def solid_samples(solid: Solid, dim: int, dx: float) -> np.ndarray:
    """Boundary particles of the placed solid, shape (dim, n) [m], sampled at ``dx``."""
    p, surf = placed_points(solid, dim)
    if dim == 3:
        s = sample_surface(p, surf.cells, dx, solid.feature_angle, surf.oriented)
    else:
        s = sample_outline(p, surf.cells, dx, solid.feature_angle)
    return np.ascontiguousarray(s.T)


def fluid_near_samples(fluid_pos: np.ndarray, samples: np.ndarray, distance: float
                       ) -> tuple[int, tuple | None]:
    """How many fluid particles (dim, n) lie closer than ``distance`` [m] (less a
    1e-6 relative tolerance) to a sample (dim, k), and the first one's position."""
    from .poisson import nearest_distance

    if samples.shape[1] == 0 or fluid_pos.shape[1] == 0:
        return 0, None
    d = nearest_distance(fluid_pos.T, samples.T, distance)
    near = d < distance * (1 - 1e-6)
    if not near.any():
        return 0, None
    k = int(np.argmax(near))
    return int(near.sum()), tuple(float(x) for x in fluid_pos[:, k])


def akinci_volumes(pos: np.ndarray, lo, hi, kernel: str, h_factor: float, dx: float
                   ) -> np.ndarray:
    """V_b = 1 / sum_k W_bk [m^d] for every boundary particle (pos (dim, n) [m], inside the
    box lo..hi), self included, with W normalised on the dx lattice (see module
    docstring). Runs on the CPU backend's parallel loop."""
    from .. import cpu
    from ..loops.density import make_boundary_volume_body
    from ..neighbours.grid import Grid
    from ..neighbours.search import static_cell_ranges
    from ..physics import params as P
    from ..physics.kernels import kernel_shape, lattice_moments

    dim = pos.shape[0]
    if pos.shape[1] == 0:
        return np.zeros(0)
    h = h_factor * dx
    ks = kernel_shape(kernel, dim, np.float64)
    w_sum, _ = lattice_moments(ks, h_factor)
    grid = Grid(dim, tuple(lo), tuple(hi), 2 * h)
    order, start, count = static_cell_ranges(grid, pos)
    sorted_pos = np.ascontiguousarray(pos[:, order])
    prm = np.zeros(P.COUNT)
    prm[P.H], prm[P.INV_H], prm[P.SUPPORT2] = h, 1.0 / h, (2 * h) ** 2
    prm[P.RHO0] = 1.0
    prm[P.W_NORM] = ks.w_norm(h) / w_sum
    psi = np.zeros(pos.shape[1])
    body = cpu.compile_body(make_boundary_volume_body(dim, np.float64, kernel))
    body(pos.shape[1], prm, sorted_pos, psi, grid.float_params(np.float64), grid.int_params(),
         grid.rank, start, count)
    vol = np.empty_like(psi)
    vol[order] = psi
    return vol


def rest_distance(kernel: str, dim: int, h_factor: float, dx: float) -> float:
    """Distance [m] at which fluid comes to rest from a flat solid surface of one layer of
    Akinci particles: where their density contribution, K(d) / K(0) with K(d) the kernel
    integrated over the surface at height d, equals what a fluid particle in the first row
    of a lattice lacks (the share of the lattice kernel sum beyond that row). About 1.3 dx
    for the cubic spline at h = 1.3 dx; fluid starting much closer is blown off."""
    from ..physics.kernels import kernel_shape

    ks = kernel_shape(kernel, dim, np.float64)
    f = np.vectorize(ks.f)
    reach = int(math.ceil(2 * h_factor)) + 1
    g = np.arange(-reach, reach + 1, dtype=float)
    axes = np.meshgrid(*([g] * dim), indexing="ij")
    q = np.sqrt(sum(a * a for a in axes)) / h_factor
    w = f(q)
    lacking = float(w[axes[-1] < 0].sum() / w.sum())
    s = np.linspace(0.0, 2 * h_factor, 2001)
    weight = np.ones_like(s) if dim == 2 else 2 * math.pi * s

    def K(d: float) -> float:
        return float(np.trapezoid(f(np.sqrt(d * d + s * s) / h_factor) * weight, s))

    k0 = K(0.0)
    lo, hi = 0.0, 2 * h_factor
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if K(mid) / k0 > lacking else (lo, mid)
    return 0.5 * (lo + hi) * dx


DATA_MESHES = ("sphere.obj", "cube.obj", "plate.obj", "circle.vtk", "square.vtk")


def data_mesh(name: str) -> str:
    """Path of a mesh shipped with sphnumba (see sphnumba/data/meshes/generate.py):
    sphere.obj, cube.obj (unit size, centred), plate.obj (1 x 1 x 0.01), and the 2D
    circle.vtk and square.vtk (unit size, centred)."""
    if name not in DATA_MESHES:
        raise ValueError(f"unknown shipped mesh {name!r}; available: {', '.join(DATA_MESHES)}")
    return os.path.join(os.path.dirname(os.path.dirname(__file__)), "data", "meshes", name)
