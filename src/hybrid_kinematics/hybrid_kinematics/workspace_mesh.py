"""Boundary surfaces of workspace grids: marching cubes, enclosed volume, distances, files.

* :class:`VoxelGrid`: values on the nodes of a regular lattice (origin + index * step) and the
  level that separates inside (values >= level) from outside;
* :func:`boundary_mesh`: the level surface by marching cubes (scikit-image's
  ``measure.marching_cubes``, Lewiner's variant), as a closed triangle mesh in metres with
  outward normals (the grid is padded with outside values so that the surface closes);
* :func:`enclosed_volume`: the volume inside a closed mesh by the divergence theorem,
  V = sum over triangles of v0 . (v1 x v2) / 6;
* :func:`surface_distances`: the symmetric Hausdorff distance between two boundaries (and its
  95th percentile and mean), from every vertex of one mesh to the nearest vertex of the other;
* :func:`write_mesh` / :func:`read_mesh`: PLY or STL files through trimesh.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple, Tuple, Union

import numpy as np

__all__ = [
    "VoxelGrid",
    "Mesh",
    "SurfaceDistances",
    "boundary_mesh",
    "enclosed_volume",
    "surface_distances",
    "write_mesh",
    "read_mesh",
]


@dataclass(frozen=True)
class VoxelGrid:
    """Values on the nodes of a regular lattice.

    Node (a, b, c) sits at ``origin + (a, b, c) * step``.

    Attributes:
        origin: (3,) position of node (0, 0, 0) in base_link, m.
        step: node spacing, m (the resolution).
        values: (nx, ny, nz) float32 values.
        level: inside where ``values >= level``.
        kind: what the values are: ``"occupancy"`` (share of the node's cell inside, 0..1) or
            ``"margin"`` (smallest constraint margin, m).
    """

    origin: np.ndarray
    step: float
    values: np.ndarray
    level: float
    kind: str

    @property
    def shape(self) -> Tuple[int, int, int]:
        """(nx, ny, nz)."""
        nx, ny, nz = self.values.shape
        return int(nx), int(ny), int(nz)

    def axis(self, n: int) -> np.ndarray:
        """Node coordinates along axis ``n`` (0 = x, 1 = y, 2 = z), m."""
        return self.origin[n] + self.step * np.arange(self.values.shape[n])

    @property
    def inside(self) -> np.ndarray:
        """(nx, ny, nz) bool: the nodes inside."""
        return np.asarray(self.values >= self.level)


class Mesh(NamedTuple):
    """A triangle mesh: vertices (V, 3) in m and faces (F, 3) vertex indices (outward)."""

    vertices: np.ndarray
    faces: np.ndarray


class SurfaceDistances(NamedTuple):
    """Distances between two boundary meshes A and B (m).

    Attributes:
        hausdorff: max(max over A of d(a, B), max over B of d(b, A)).
        a_to_b: max over the vertices of A of the distance to B.
        b_to_a: max over the vertices of B of the distance to A.
        p95: 95th percentile of both directions' distances together.
        mean: mean of both directions' distances together.
    """

    hausdorff: float
    a_to_b: float
    b_to_a: float
    p95: float
    mean: float


def boundary_mesh(grid: VoxelGrid) -> Mesh:
    """The level surface of ``grid`` by marching cubes, closed, in base_link metres.

    The values are padded by one layer of outside nodes on every side, so a set that
    touches the grid's edge is closed there. Triangles are oriented with outward normals
    (positive enclosed volume).

    Raises:
        ValueError: no node is inside (no surface).
    """
    inside = grid.values >= grid.level
    if not np.any(inside):
        raise ValueError("the grid has no node inside: the set is empty at this resolution")
    from skimage.measure import marching_cubes  # imported here: scikit-image loads slowly

    outside = float(min(np.min(grid.values), grid.level) - 1.0)
    values = np.asarray(grid.values, dtype=np.float32)  # no copy of a float32 lattice
    padded = np.pad(values, 1, constant_values=outside)
    del values
    verts, faces, _, _ = marching_cubes(
        padded, level=grid.level, spacing=(grid.step, grid.step, grid.step)
    )
    verts = verts.astype(float) + (np.asarray(grid.origin, dtype=float) - grid.step)
    faces = np.asarray(faces, dtype=np.int64)
    # Vertices that marching cubes put at the same place (an edge's end exactly on the level)
    # become one, and the triangles that collapse with them go: a closed 2-manifold remains.
    verts, faces = _merge_duplicates(verts, faces)
    if _signed_volume(verts, faces) < 0.0:
        faces = faces[:, ::-1].copy()
    return Mesh(verts, faces)


def _merge_duplicates(verts: np.ndarray, faces: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Merge bit-identical vertices and drop the triangles that collapse (rare: fast path)."""
    key = np.ascontiguousarray(verts).view(np.uint64).reshape(-1, 3)
    mixed = key[:, 0] ^ (key[:, 1] * np.uint64(0x9E3779B97F4A7C15)) ^ (key[:, 2] << np.uint64(7))
    order = np.argsort(mixed, kind="stable")
    same = mixed[order[1:]] == mixed[order[:-1]]
    if not np.any(same):
        return verts, faces
    target = np.arange(verts.shape[0])
    for a, b in zip(order[:-1][same], order[1:][same]):
        if np.array_equal(verts[a], verts[b]):
            target[b] = target[a]
    faces = target[faces]
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    used, inverse = np.unique(faces[keep], return_inverse=True)
    return verts[used], inverse.reshape(-1, 3)


def _signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Sum over triangles of v0 . (v1 x v2) / 6 (positive for outward normals)."""
    v0, v1, v2 = (vertices[faces[:, n]] for n in range(3))
    return float(np.einsum("ij,ij->", v0, np.cross(v1, v2)) / 6.0)


def enclosed_volume(mesh: Mesh) -> float:
    """Volume (m^3) inside a closed, consistently oriented triangle mesh.

    The divergence theorem: V = sum over triangles of v0 . (v1 x v2) / 6, exact for the
    polyhedron; its distance to the true volume is the marching-cubes error.
    """
    return abs(_signed_volume(mesh.vertices, mesh.faces))


def surface_distances(a: Mesh, b: Mesh) -> SurfaceDistances:
    """Symmetric Hausdorff distance (and p95, mean) between the vertex sets of two meshes.

    Each vertex is a point on its surface (marching cubes puts vertices on the level surface),
    and its distance to the nearest vertex of the other mesh bounds its distance to that
    surface from above by at most the other mesh's vertex spacing (<= the grid step).
    """
    from scipy.spatial import cKDTree

    d_ab, _ = cKDTree(b.vertices).query(a.vertices)
    d_ba, _ = cKDTree(a.vertices).query(b.vertices)
    both = np.concatenate([d_ab, d_ba])
    return SurfaceDistances(
        hausdorff=float(both.max()),
        a_to_b=float(d_ab.max()),
        b_to_a=float(d_ba.max()),
        p95=float(np.percentile(both, 95.0)),
        mean=float(both.mean()),
    )


def write_mesh(path: Union[str, Path], mesh: Mesh) -> Path:
    """Write a mesh as binary PLY (``.ply``) or STL (``.stl``) with trimesh.

    Raises:
        ValueError: another file extension.
    """
    import trimesh

    out = Path(path)
    kind = out.suffix.lower().lstrip(".")
    if kind not in ("ply", "stl"):
        raise ValueError(f"mesh file must end in .ply or .stl, got {out.name!r}")
    tm = trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.faces, process=False)
    out.parent.mkdir(parents=True, exist_ok=True)
    tm.export(out, file_type=kind)
    return out


def read_mesh(path: Union[str, Path]) -> Mesh:
    """Read a PLY or STL mesh with trimesh (vertices merged)."""
    import trimesh

    tm = trimesh.load_mesh(Path(path), process=True)
    return Mesh(np.asarray(tm.vertices, dtype=float), np.asarray(tm.faces, dtype=np.int64))
