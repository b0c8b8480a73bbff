"""Reading and checking the triangle meshes (3D) and polylines (2D) that solids come from.

Any file meshio reads (.obj, .stl, .ply, .off, .vtk, .vtu, .msh, ...) is accepted. What is
done to it, and what is refused with a ``MeshError`` naming the file, the problem and a fix:

- missing or unreadable file, unknown extension: refused;
- coordinates that are NaN or infinite: refused;
- coincident vertices (STL stores every facet's corners separately): merged, to a
  tolerance of 1e-9 of the bounding-box diagonal;
- 3D: triangles are kept, quads and polygons are split into triangles (a fan from their
  first corner, which is exact for convex polygons); a file with none of these is refused;
- 2D: line cells give the outline; without them, the boundary edges of a triangle mesh
  lying in the x-y plane do; anything else is refused;
- zero-area triangles (zero-length segments in 2D) carry no surface: they are dropped
  with a ``MeshWarning``; a file with nothing else is refused;
- non-manifold: an edge shared by more than two triangles (in 2D a vertex shared by more
  than two segments) is refused;
- open surfaces (boundary edges: a plate, a single sheet) are allowed, since sampling
  needs only the surface; ``SurfaceMesh.closed`` says whether the surface is watertight,
  and anything that needs inside and outside must check it.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass

import numpy as np

MERGE_TOLERANCE = 1e-9  # vertex merge tolerance, relative to the bounding-box diagonal


class MeshError(ValueError):
    """A mesh file cannot be used as a solid; the message names the file, what is wrong and
    how to fix it."""


class MeshWarning(UserWarning):
    """A mesh file was repaired on reading (zero-area triangles dropped)."""


@dataclass(frozen=True)
class SurfaceMesh:
    """A checked surface in the file's own units.

    points: (n, dim) vertex coordinates; cells: (m, 3) vertex indices of the triangles
    (dim 3) or (m, 2) of the segments (dim 2); closed: every edge is shared by exactly two
    triangles (every vertex by exactly two segments in 2D); oriented: neighbouring
    triangles (segments) traverse their shared edge (vertex) in opposite directions.
    """

    path: str
    dim: int
    points: np.ndarray
    cells: np.ndarray
    closed: bool
    oriented: bool

    @property
    def n_cells(self) -> int:
        """Number of triangles (3D) or segments (2D)."""
        return int(self.cells.shape[0])


def extensions() -> list[str]:
    """File extensions meshio can read."""
    import meshio

    return sorted(meshio.extension_to_filetypes)


def read_mesh(path, dim: int = 3) -> SurfaceMesh:
    """Read and check the surface of a solid from ``path`` (see the module docstring).

    dim: 3 for a triangle surface, 2 for a closed or open polyline in the x-y plane.
    Raises ``MeshError`` with the file name, the problem and a fix.
    """
    import meshio

    path = os.fspath(path)
    if not os.path.exists(path):
        raise MeshError(f"mesh file {path!r} not found (working directory {os.getcwd()!r}); "
                        "check the path")
    if os.path.isdir(path):
        raise MeshError(f"mesh path {path!r} is a directory; pass a mesh file")
    known = extensions()
    if not any(path.lower().endswith(e) for e in known):
        raise MeshError(f"mesh file {path!r} has an unknown format; use a file that meshio "
                        f"reads, with one of the extensions {', '.join(known)}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = meshio.read(path)
    except Exception as e:  # meshio raises many types for broken files
        raise MeshError(f"cannot read mesh file {path!r}: {type(e).__name__}: {e}; check that "
                        "the file is complete and its extension matches its contents") from e
    pts = np.asarray(m.points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[0] == 0:
        raise MeshError(f"mesh file {path!r} has no vertices; export the solid's surface")
    if pts.shape[1] < 3:
        pts = np.hstack([pts, np.zeros((pts.shape[0], 3 - pts.shape[1]))])
    pts = pts[:, :3]
    blocks = [(c.type, np.asarray(c.data, dtype=np.int64)) for c in m.cells if len(c.data)]
    if dim == 3:
        return _surface(path, pts, blocks)
    if dim == 2:
        return _outline(path, pts, blocks)
    raise ValueError(f"dim must be 2 or 3, got {dim!r}")


def _check_finite(path: str, pts: np.ndarray, used: np.ndarray) -> None:
    bad = ~np.all(np.isfinite(pts[used]), axis=1)
    if bad.any():
        k = int(used[np.argmax(bad)])
        raise MeshError(f"mesh file {path!r} has {int(bad.sum())} vertices with NaN or infinite "
                        f"coordinates (first: vertex {k} = {tuple(pts[k])}); fix or remove them "
                        "in the mesh")


def _merge(pts: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge coincident vertices and drop unused ones; returns (points, cells)."""
    used = np.unique(cells)
    p = pts[used]
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    tol = MERGE_TOLERANCE * diag if diag > 0 else 1.0
    key = np.round(p / tol).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    remap = np.full(pts.shape[0], -1, np.int64)
    remap[used] = inverse.ravel()
    return p[first], remap[cells]


def _triangles(path: str, blocks) -> np.ndarray:
    tris = []
    for kind, data in blocks:
        if kind == "triangle":
            tris.append(data)
        elif kind in ("quad", "polygon") or kind.startswith("polygon"):
            # a fan from the first corner: exact for convex polygons
            n = data.shape[1]
            for k in range(1, n - 1):
                tris.append(data[:, [0, k, k + 1]])
    if not tris:
        found = sorted({k for k, _ in blocks}) or ["none"]
        raise MeshError(f"mesh file {path!r} has no surface cells (triangles, quads or "
                        f"polygons); its cells are: {', '.join(found)}. Export the solid's "
                        "surface as a triangle mesh")
    return np.concatenate(tris)


def _drop_degenerate(path: str, pts: np.ndarray, cells: np.ndarray, what: str) -> np.ndarray:
    """Drop zero-measure cells (area of a triangle, length of a segment) with a warning."""
    e1 = pts[cells[:, 1]] - pts[cells[:, 0]]
    if cells.shape[1] == 3:
        size = 0.5 * np.linalg.norm(np.cross(e1, pts[cells[:, 2]] - pts[cells[:, 0]]), axis=1)
        unit, power = "area", 2
    else:
        size = np.linalg.norm(e1, axis=1)
        unit, power = "length", 1
    diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    bad = size <= (1e-10 * diag) ** power
    if bad.all():
        raise MeshError(f"mesh file {path!r}: all {cells.shape[0]} {what}s have zero {unit}; "
                        "the mesh describes no surface")
    if bad.any():
        warnings.warn(f"mesh file {path!r}: dropped {int(bad.sum())} {what}s of zero {unit} "
                      f"(first: {what} {int(np.argmax(bad))}); they carry no surface",
                      MeshWarning, stacklevel=3)
    return cells[~bad]


def _surface(path: str, pts: np.ndarray, blocks) -> SurfaceMesh:
    tris = _triangles(path, blocks)
    if tris.min() < 0 or tris.max() >= pts.shape[0]:
        raise MeshError(f"mesh file {path!r} has triangles that refer to missing vertices; "
                        "re-export the mesh")
    _check_finite(path, pts, np.unique(tris))
    pts, tris = _merge(pts, tris)
    tris = _drop_degenerate(path, pts, tris, "triangle")
    edges, counts, inverse = _edge_table(tris)
    if (counts > 2).any():
        k = int(np.argmax(counts > 2))
        a, b = pts[edges[k, 0]], pts[edges[k, 1]]
        raise MeshError(f"mesh file {path!r} is not manifold: {int((counts > 2).sum())} edges "
                        f"are shared by more than two triangles (first: {tuple(a)} - {tuple(b)}, "
                        f"by {int(counts[k])}); repair the mesh (remove duplicate or touching "
                        "faces) or split it into separate solids")
    closed = bool((counts == 2).all())
    oriented = _consistently_oriented(tris, counts, inverse)
    return SurfaceMesh(path, 3, pts, tris, closed, oriented)


def _edge_table(tris: np.ndarray):
    """Unique undirected edges (k, 2), how many triangles share each, and the edge of each
    triangle side (m, 3)."""
    directed = np.stack([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]], axis=1)
    und = np.sort(directed.reshape(-1, 2), axis=1)
    edges, inverse, counts = np.unique(und, axis=0, return_inverse=True, return_counts=True)
    return edges, counts, inverse.reshape(-1, 3)


def _consistently_oriented(tris: np.ndarray, counts: np.ndarray, inverse: np.ndarray) -> bool:
    """Whether every edge shared by two triangles is traversed in opposite directions."""
    forward = np.stack([tris[:, 0] < tris[:, 1], tris[:, 1] < tris[:, 2],
                        tris[:, 2] < tris[:, 0]], axis=1).ravel()
    edge = inverse.ravel()
    n_forward = np.bincount(edge, weights=forward, minlength=counts.size)
    shared = counts == 2
    return bool(np.all(n_forward[shared] == 1))


def _outline(path: str, pts: np.ndarray, blocks) -> SurfaceMesh:
    lines = [d for k, d in blocks if k == "line"]
    if lines:
        segs = np.concatenate(lines)
        source = "line cells"
    else:
        try:
            tris = _triangles(path, blocks)
        except MeshError:
            found = sorted({k for k, _ in blocks}) or ["none"]
            raise MeshError(
                f"mesh file {path!r} cannot be a 2D solid: 2D solids need a polyline (line "
                "cells, e.g. in a .vtk or .vtu file) or a triangle mesh in the x-y plane, "
                f"whose outline is used; its cells are: {', '.join(found)}") from None
        used = np.unique(tris)
        _check_finite(path, pts, used)
        z = pts[used, 2]
        extent = float(np.ptp(pts[used], axis=0).max())
        if np.ptp(z) > 1e-9 * max(extent, 1e-300):
            raise MeshError(
                f"mesh file {path!r} cannot be a 2D solid: its triangles span z = {z.min():g} "
                f"to {z.max():g}; 2D solids need a polyline (line cells) or a triangle mesh "
                "in the x-y plane (all z equal)")
        pts, tris = _merge(pts, tris)
        tris = _drop_degenerate(path, pts, tris, "triangle")
        edges, counts, _ = _edge_table(tris)
        if (counts > 2).any():
            raise MeshError(f"mesh file {path!r} is not manifold: {int((counts > 2).sum())} "
                            "edges are shared by more than two triangles; repair the mesh")
        segs = edges[counts == 1]
        source = "triangle outline"
    if segs.min() < 0 or segs.max() >= pts.shape[0]:
        raise MeshError(f"mesh file {path!r} has segments that refer to missing vertices; "
                        "re-export the mesh")
    _check_finite(path, pts, np.unique(segs))
    if source == "line cells":
        z = pts[np.unique(segs), 2]
        if np.ptp(z) > 0:
            raise MeshError(f"mesh file {path!r}: the 2D polyline spans z = {z.min():g} to "
                            f"{z.max():g}; put it in the x-y plane (all z equal)")
    pts, segs = _merge(pts, segs)
    segs = _drop_degenerate(path, pts, segs, "segment")
    degree = np.bincount(segs.ravel(), minlength=pts.shape[0])
    if (degree > 2).any():
        k = int(np.argmax(degree > 2))
        raise MeshError(f"mesh file {path!r} is not manifold: {int((degree > 2).sum())} "
                        f"vertices are shared by more than two segments (first: "
                        f"{tuple(pts[k, :2])}, by {int(degree[k])}); split the outline into "
                        "simple polylines, one solid each")
    used = degree > 0
    closed = bool(np.all(degree[used] == 2))
    starts = np.bincount(segs[:, 0], minlength=pts.shape[0])
    oriented = bool(np.all(starts[used] <= 1))
    return SurfaceMesh(path, 2, pts[:, :2].copy(), segs, closed, oriented)
