"""Triangle meshes made small enough to inline in a page: vertex clustering, and smooth normals.

A visual mesh of example-robot-data's Panda has 10,000 to 20,000 triangles a
link (150,000 for the arm): some 4 MB of float32 data, more as base64. A
page needs far fewer to show the shape. Quadric decimation
(``trimesh.simplify_quadric_decimation``) needs the optional
``fast_simplification`` package; vertex clustering needs nothing but numpy:
the vertices in one cell of a regular grid become their mean, and the
triangles whose corners fall into fewer than three cells disappear. It keeps
the silhouette to within a cell's size, which is what a view needs.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cluster", "decimate", "vertex_normals"]

_MAX_BISECTIONS = 12  # grid sizes tried per mesh: each halves the interval of cells-per-side


def cluster(vertices: np.ndarray, faces: np.ndarray, cells: int) -> tuple[np.ndarray, np.ndarray]:
    """Merge the vertices that share a cell of a ``cells``-per-side grid over the mesh's bounding box.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
        Vertex positions [m].
    faces : ndarray, shape (F, 3)
        Vertex indices of each triangle.
    cells : int
        Grid cells along the bounding box's longest side, >= 1.

    Returns
    -------
    vertices : ndarray, shape (V', 3)
        The mean position of the vertices in each occupied cell.
    faces : ndarray, shape (F', 3)
        The triangles whose corners lie in three different cells, each once.
    """
    lo = vertices.min(axis=0)
    size = float(np.max(vertices.max(axis=0) - lo))
    if size <= 0 or faces.shape[0] == 0:
        return vertices, faces
    step = size / cells
    keys = np.floor((vertices - lo) / step).astype(np.int64)
    keys = np.minimum(keys, cells - 1)
    flat = keys[:, 0] + cells * (keys[:, 1] + cells * keys[:, 2])  # one integer per cell: 1-D unique is fast
    _, index, counts = np.unique(flat, return_inverse=True, return_counts=True)
    index = index.reshape(-1)
    merged = np.zeros((counts.shape[0], 3))
    np.add.at(merged, index, vertices)
    merged /= counts[:, None]
    f = index[faces]
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    f = f[keep]
    if f.shape[0]:
        # one copy of each triangle (the same three cells in the same winding), first come first kept
        canon = np.sort(f, axis=1)
        m = np.int64(counts.shape[0])
        _, first = np.unique((canon[:, 0] * m + canon[:, 1]) * m + canon[:, 2], return_index=True)
        f = f[np.sort(first)]
    used = np.unique(f)
    remap = np.full(merged.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(used.shape[0])
    return merged[used], remap[f]


def decimate(vertices: np.ndarray, faces: np.ndarray, max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """The mesh with at most ``max_faces`` triangles: the finest clustering grid that gives so few.

    A mesh already that small is returned unchanged. The grid size is found
    by bisection on the cells per side (the triangle count grows with it,
    nearly monotonically); when even the coarsest grid tried gives more, its
    mesh is returned.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
    faces : ndarray, shape (F, 3)
    max_faces : int
        >= 1.

    Returns
    -------
    vertices : ndarray, shape (V', 3)
    faces : ndarray, shape (F', 3)
    """
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    if faces.shape[0] <= max_faces:
        return vertices, faces
    lo, hi = 2, max(4, int(np.sqrt(faces.shape[0])) * 4)
    best = cluster(vertices, faces, lo)
    for _ in range(_MAX_BISECTIONS):
        if hi - lo <= 1:
            break
        mid = (lo + hi) // 2
        trial = cluster(vertices, faces, mid)
        if trial[1].shape[0] <= max_faces:
            lo, best = mid, trial
        else:
            hi = mid
    return best


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals at the vertices: the area-weighted mean of the normals of the triangles around each.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
    faces : ndarray, shape (F, 3)

    Returns
    -------
    ndarray, shape (V, 3)
        Unit vectors (+z where a vertex has no triangle of nonzero area).
    """
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length: twice the area
    out = np.zeros_like(v)
    for k in range(3):
        np.add.at(out, f[:, k], cross)
    norm = np.linalg.norm(out, axis=1)
    flat = norm <= 0
    out[flat] = (0.0, 0.0, 1.0)
    norm[flat] = 1.0
    return out / norm[:, None]
