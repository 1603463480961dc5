"""A synthetic table seen by a camera, and boxes resting on it (camera frame, metres)."""

import numpy as np

from perception.table.plane import TablePlane

# A camera 0.6 m from a table it looks down on at 40 deg (OpenCV frame: y down, z forward).
UP = np.array([0.0, -np.cos(np.radians(40)), -np.sin(np.radians(40))])
TABLE = TablePlane(UP, 0.6)


def in_plane_basis(n):
    u = np.cross([1.0, 0.0, 0.0], n)
    u /= np.linalg.norm(u)
    return u, np.cross(u, n)


def box_surface_points(R, t, size, rng, n=3000):
    """Points on the five faces of a box that are not its bottom (-y), camera frame."""
    local = rng.uniform(-0.5, 0.5, (n, 3)) * size
    face = rng.integers(0, 5, n)  # 0: +y (top), 1/2: +-x, 3/4: +-z
    local[face == 0, 1] = size[1] / 2
    for k, (axis, sign) in enumerate([(0, 1), (0, -1), (2, 1), (2, -1)], start=1):
        local[face == k, axis] = sign * size[axis] / 2
    return local @ R.T + t


def resting_box(yaw_deg, size, centre_on_plane):
    u, w = in_plane_basis(UP)
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    x = c * u + s * w
    R = np.stack([x, UP, np.cross(x, UP)], axis=1)
    return R, centre_on_plane + size[1] / 2 * UP


def table_centre():
    return np.array([0.0, 0.0, 1.0]) * (0.6 / -UP[2])  # where the optical axis meets the table
