"""Point sets of simple shapes for the grasping tests."""

import numpy as np


def cylinder_points(centre, radius, height, n=4000, seed=0):
    """(n, 3) points on the side and top of an upright cylinder standing at ``centre``."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(0, height, n)
    side = np.stack([radius * np.cos(phi), radius * np.sin(phi), z], axis=1)
    r = radius * np.sqrt(rng.uniform(0, 1, n))
    top = np.stack([r * np.cos(phi), r * np.sin(phi), np.full(n, height)], axis=1)
    return np.concatenate([side, top]) + centre


def spilled_mask_points():
    """An 8 cm tall can's points and, 1.5 cm beside it, the top of a taller neighbour's neck
    (what a mask spilling over the can's outline brings): (N, 3), the can's points first,
    and how many of them there are."""
    can = cylinder_points([0.5, 0.1, 0.0], 0.03, 0.08)
    neck = cylinder_points([0.557, 0.1, 0.16], 0.012, 0.04, n=300, seed=1)
    return np.concatenate([can, neck]), len(can)


def seen_lying_cylinder_points(centre_xy, radius, length, camera, n=6000, seed=0):
    """(N, 3) points of a cylinder lying on the table (z = 0) along y, as a ``camera`` at (3,)
    sees them: its side where the surface faces the camera, the far flank hidden."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0, 2 * np.pi, n)
    normal = np.stack([np.cos(phi), np.zeros(n), np.sin(phi)], axis=1)
    points = radius * normal + [centre_xy[0], centre_xy[1], radius]
    points[:, 1] += rng.uniform(-length / 2, length / 2, n)
    facing = np.einsum("ij,ij->i", normal, np.asarray(camera, float) - points) > 0
    return points[facing & (points[:, 2] > 0.002)]


def upright(x, y, yaw, half_height):
    """T_world_obj of an object standing on the table (its y axis up) at (x, y), turned by
    ``yaw`` (rad), its centre ``half_height`` above the table."""
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, 0, s], [s, 0, -c], [0, 1, 0]]
    T[:3, 3] = [x, y, half_height]
    return T


def box_points(centre, half_extents, n=3000, seed=0):
    """(n, 3) points on the top and the four sides of a box standing on the table at ``centre``
    (x, y of its middle; its bottom at z = 0), ``half_extents`` (3,) along world x, y, z."""
    rng = np.random.default_rng(seed)
    h = np.asarray(half_extents, float)
    p = rng.uniform(-1, 1, (n, 3)) * h
    face = rng.integers(0, 5, n)  # 0: the top; 1-4: the sides at -x, +x, -y, +y
    p[face == 0, 2] = h[2]
    for k, (axis, sign) in enumerate(((0, -1), (0, 1), (1, -1), (1, 1)), start=1):
        p[face == k, axis] = sign * h[axis]
    return p + [centre[0], centre[1], h[2]]
