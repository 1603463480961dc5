"""Camera: top-down across the body's depth, beside the lens (a centred grasp hits the lens).

Seen points let the planner find where the lens and the grip leave room; without them, 0.35 of
the width clears most lenses. The prism hump stands ~1 cm above the body, so the fingers reach
3.5 cm below the top. Turned about z the body keeps its lens at +z and its bottom is as wide
as its top: the body grasps hold upside down. A camera on its back whose short lens stops the
full-depth grasps may be taken by a shallow one over its seen top.
"""

import numpy as np

from grasping.categories import CategoryGrasps
from grasping.grasps import DOWN, CanonicalGrasp, tcp_pose


def camera_grasps(size, points, table_up):
    sx, sy, sz = (float(v) for v in size)
    body_depth = min(0.045, sz)
    z_body = -sz / 2 + body_depth / 2  # the lens sticks out toward +z
    # Nearer the middle the better: less torque about the closing axis.
    offsets = np.linspace(-0.4, 0.4, 9) if points is not None else np.array([-0.35, 0.35])
    return [CanonicalGrasp("body", tcp_pose([f * sx, sy / 2 - 0.035, z_body], DOWN,
                                            [0.0, 0.0, 1.0]), body_depth, 1.0 - 0.5 * abs(f))
            for f in offsets]


GRASPS = CategoryGrasps("camera", camera_grasps, turned_over=(2, ("body",)),
                        shallow_seen_top=True)
