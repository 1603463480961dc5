"""Laptop: the lid's top edge, or its side edges, closing across the lid.

The lid is found from the observed points, not the estimated pose (a 20 deg heading error
turned a lid read off the pose, and the fingers closed on its face). A closed laptop lying
flat has no edge the fingers can reach; one turned over onto the lid's back has its base
standing up, which pinched by its front edge held 2 times of 14 in five- and ten-object
piles (the oracle's poses among them), where grasps over the seen top held 4 of 6: no
category grasp either way.
"""

import numpy as np

from grasping.categories import CategoryGrasps
from grasping.grasps import RIM_DEPTH_M, Y_UP, CanonicalGrasp, tcp_pose

LID_ABOVE_BASE_M = 0.03
"""Laptop points this high above the cloud's lowest are the lid (bases are <= 2 cm)."""


def laptop_grasps(size: np.ndarray, points: np.ndarray | None,
                  table_up: np.ndarray = Y_UP) -> list[CanonicalGrasp]:
    """Pinches of the lid's top edge, closing across the lid, from the observed points.

    The lid is the part of the cloud more than `LID_ABOVE_BASE_M` above its
    lowest points (the base on the table). A plane fitted to it (3D PCA: the
    least direction is its normal) gives the closing direction; the in-plane
    direction nearest to the table's up runs from the hinge to the top edge.

    Args:
        size: (3,) extents; points (N, 3) observed, canonical frame.
        table_up: (3,) the table normal in the canonical frame (the estimate's y
            axis may be tilted by 20 deg).
    """
    if points is None or float(size[1]) < 0.05 or float(table_up[1]) < 0.0:
        return []  # closed, or turned over: see the module's docstring
    height = points @ table_up
    lid = points[height > np.percentile(height, 1) + LID_ABOVE_BASE_M]
    if len(lid) < 20:
        return []
    centre = lid.mean(axis=0)
    normal = np.linalg.svd(lid - centre, full_matrices=False)[2][2]
    up = table_up - (table_up @ normal) * normal
    if np.linalg.norm(up) < 0.25:
        return []  # the fitted plane lies within 15 deg of flat: no lid standing up
    up /= np.linalg.norm(up)
    hinge = np.cross(up, normal)
    local = lid - centre
    extent = float(np.percentile(local @ up, 98))
    lo, hi = np.percentile(local @ hinge, [2, 98])
    edge = centre + (extent - RIM_DEPTH_M) * up + 0.5 * (lo + hi) * hinge
    grasps = [CanonicalGrasp("lid", tcp_pose(edge + f * (hi - lo) * hinge, -up, normal), 0.01,
                             1.0) for f in (0.0, -0.2, 0.2)]
    # The lid's side edges, approached across the hinge: a lid leaning back far
    # from the base puts its top edge out of the arm's reach.
    middle = centre + 0.5 * (lo + hi) * hinge
    for side, end in ((1.0, hi), (-1.0, lo)):
        position = middle + (end - 0.5 * (lo + hi) - side * RIM_DEPTH_M) * hinge
        grasps.append(CanonicalGrasp("lid_side", tcp_pose(position, -side * hinge, normal),
                                     0.01, 0.6))
    return grasps


GRASPS = CategoryGrasps("laptop", laptop_grasps)
