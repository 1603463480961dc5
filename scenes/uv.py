"""Texture coordinates for the procedural parts: a cylinder atlas and a box atlas.

Coordinates are given per face corner (``face_uv`` indexes ``uv`` three times
per face), not per vertex: a revolved mesh shares its vertices across the
seam and between side and cap, and a per-vertex UV would smear the texture
over the faces that cross them. MuJoCo takes exactly this form
(``usertexcoord`` + ``userfacetexcoord``). Written by hand: trimesh's unwrap
needs xatlas, and an automatic atlas would not put a can's label where a
label goes.

Atlases (u to the right, v up, both in [0, 1]):

    cylinder:  +--------------------------+-----+
               |                          | top |   side: u = angle / 2 pi around
               |   side (u around,        +-----+   the axis, v = height
               |   v along the axis)      | bot |   caps: discs, centre at the
               +--------------------------+-----+   middle of their cell
               0                      SIDE_U    1

    box:       +-------+-------+-------+
               |  -y   |  +z   |  -z   |   each cell: the face seen from
               +-------+-------+-------+   outside, u and v along the face's
               |  +x   |  -x   |  +y   |   two tangent axes
               +-------+-------+-------+
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CYLINDER_ATLAS = (256, 640)
"""(H, W) of a cylinder-atlas texture: the cap cells come out square, 128 x 128 px."""
SIDE_U = 0.78
"""Share of the cylinder atlas's width taken by the side (the caps share the rest)."""
CAP_U = 0.8
"""Where the cap cells begin (a gap after SIDE_U keeps the seam's overshoot off them)."""
CAP_COS = 0.9
"""Faces whose normal is within ~25 deg of the axis are caps."""
BOX_CELLS = {(0, 1): (0, 0), (0, -1): (1, 0), (1, 1): (2, 0),
             (1, -1): (0, 1), (2, 1): (1, 1), (2, -1): (2, 1)}
"""(axis, sign) of a box face -> (column, row) of its atlas cell (row 0 at the bottom)."""


@dataclass(frozen=True)
class FaceUV:
    """Texture coordinates of a mesh, per face corner."""

    uv: np.ndarray
    """(T, 2) float texture coordinates in [0, 1]."""
    face_uv: np.ndarray
    """(F, 3) int indices into ``uv`` of each face's corners (same order as the faces)."""


def _per_corner(uv_corners: np.ndarray) -> FaceUV:
    """(F, 3, 2) corner coordinates -> `FaceUV`."""
    n_faces = len(uv_corners)
    return FaceUV(uv_corners.reshape(-1, 2).astype(np.float64),
                  np.arange(3 * n_faces, dtype=np.int64).reshape(n_faces, 3))


def cylinder_uv(vertices: np.ndarray, faces: np.ndarray, axis: int = 1) -> FaceUV:
    """Cylinder-atlas coordinates of a mesh revolved about a coordinate ``axis``.

    Args:
        vertices: (V, 3) in a frame whose ``axis`` is the symmetry axis.
        faces: (F, 3) vertex indices.
    """
    corners = vertices[faces]                                           # (F, 3, 3)
    a, b = [k for k in range(3) if k != axis]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = normals / np.maximum(lengths, 1e-12)
    lo, hi = vertices[:, axis].min(), vertices[:, axis].max()
    height = (corners[..., axis] - lo) / max(hi - lo, 1e-9)              # (F, 3)
    angle = np.arctan2(corners[..., b], corners[..., a])                 # (F, 3)
    # Unwrap each face about its first corner: a face across the seam keeps its corners
    # together (u may run a little past 1 there, into the gap before the caps).
    angle = angle[:, :1] + (angle - angle[:, :1] + np.pi) % (2 * np.pi) - np.pi
    angle = angle - 2 * np.pi * (angle.max(axis=1, keepdims=True) > np.pi)
    # u grows to the right as seen from outside (toward decreasing angle), so print reads
    # unmirrored.
    side = np.stack([SIDE_U * (np.pi - angle) / (2 * np.pi), height], axis=-1)
    radius = max(float(np.abs(vertices[:, [a, b]]).max()), 1e-9)
    cell = (1 - CAP_U) / 2 * 0.95                                        # disc radius in u
    disc = np.stack([corners[..., a], corners[..., b]], axis=-1) / radius * cell
    facing = normals[:, axis]
    top = facing > CAP_COS
    bottom = facing < -CAP_COS
    uv = side.copy()
    centre_u = (1 + CAP_U) / 2
    aspect = CYLINDER_ATLAS[1] / CYLINDER_ATLAS[0]  # round discs in the (H, W) image
    uv[top] = disc[top] * [1, aspect] + [centre_u, 0.75]
    uv[bottom] = disc[bottom] * [1, aspect] + [centre_u, 0.25]
    return _per_corner(uv)


def box_uv(vertices: np.ndarray, faces: np.ndarray, rotation: np.ndarray | None = None
           ) -> FaceUV:
    """Box-atlas coordinates of a box-like mesh.

    Args:
        vertices: (V, 3).
        faces: (F, 3).
        rotation: (3, 3) orientation of the box in the mesh's frame (a turned lid), or None.
    """
    R = np.eye(3) if rotation is None else np.asarray(rotation)
    local = (vertices - vertices.mean(axis=0)) @ R                       # box frame
    lo, hi = local.min(axis=0), local.max(axis=0)
    corners = local[faces]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    axis = np.argmax(np.abs(normals), axis=1)
    sign = np.sign(normals[np.arange(len(faces)), axis]).astype(int)
    unit = (corners - lo) / np.maximum(hi - lo, 1e-9)                     # (F, 3, 3) in [0, 1]
    uv = np.empty(corners.shape[:2] + (2,))
    for (ax, sg), (col, row) in BOX_CELLS.items():
        pick = (axis == ax) & (sign == sg)
        # Tangent axes of the face, ordered so that the face reads unmirrored from outside.
        t1, t2 = {0: (2, 1), 1: (0, 2), 2: (0, 1)}[ax]
        u = unit[pick][..., t1]
        if (ax == 0 and sg > 0) or (ax == 2 and sg < 0) or (ax == 1 and sg < 0):
            u = 1 - u
        v = unit[pick][..., t2]
        if ax == 1:
            v = 1 - v if sg > 0 else v
        uv[pick] = np.stack([(col + 0.02 + 0.96 * u) / 3, (row + 0.02 + 0.96 * v) / 2],
                            axis=-1)
    return _per_corner(uv)


def box_cell(axis: int, sign: int, height: int, width: int) -> tuple[slice, slice]:
    """Rows and columns of a box face's cell in an (height, width) atlas image (row 0 at the
    top of the image, where v = 1)."""
    col, row = BOX_CELLS[(axis, sign)]
    rows = slice(round(height * (1 - (row + 1) / 2)), round(height * (1 - row / 2)))
    return rows, slice(round(width * col / 3), round(width * (col + 1) / 3))


def cylinder_cells(height: int, width: int) -> dict[str, tuple[slice, slice]]:
    """(rows, columns) of the side, top cap and bottom cap cells in an (height, width)
    cylinder-atlas image (row 0 at the top of the image)."""
    caps = slice(round(width * CAP_U), width)
    return {"side": (slice(0, height), slice(0, round(width * SIDE_U))),
            "top": (slice(0, height // 2), caps), "bottom": (slice(height // 2, height), caps)}
