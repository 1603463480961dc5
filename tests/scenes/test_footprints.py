import numpy as np

from scenes.footprints import canonical_footprint, placed_footprint, polygon_gap
from scenes.registry import make_instance


def _square(x, y, side=0.1):
    h = side / 2
    return np.array([[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]])


def test_the_gap_of_two_squares_is_their_distance_and_zero_when_they_overlap():
    assert abs(polygon_gap(_square(0, 0), _square(0.15, 0)) - 0.05) < 1e-12
    assert abs(polygon_gap(_square(0, 0), _square(0.15, 0.15)) - np.hypot(0.05, 0.05)) < 1e-12
    assert polygon_gap(_square(0, 0), _square(0.05, 0.02)) == 0.0


def test_a_placed_footprint_turns_with_the_yaw_as_the_world_does():
    laptop = make_instance("laptop", 2000000)
    shape = canonical_footprint(laptop)
    extent = np.ptp(shape, axis=0)  # canonical (x, z)
    np.testing.assert_allclose(np.ptp(placed_footprint(shape, 0.5, 0, 0.0), axis=0), extent)
    turned = placed_footprint(shape, 0.5, 0, np.pi / 2)
    np.testing.assert_allclose(np.ptp(turned, axis=0), extent[::-1], atol=1e-9)


def test_footprints_match_the_simulated_objects():
    """Upright and lying, the footprint is the outline of the body MuJoCo holds there."""
    from scenes.layout import Placement
    from sim.world import World, WorldConfig

    for category, seed, lying in (("laptop", 2000001, False), ("bottle", 2000002, True),
                                  ("mug", 2000003, False)):
        p = Placement(category, seed, 0.5, 0.1, 0.7, lying)
        world = World.build([p], WorldConfig(robot=False))
        obj = world.objects[0]
        T = world.T_world_obj(obj)
        v = np.concatenate([q.mesh.vertices for q in obj.instance.parts]) @ T[:3, :3].T + T[:3, 3]
        polygon = placed_footprint(canonical_footprint(obj.instance, lying), p.x, p.y, p.yaw)
        np.testing.assert_allclose(v[:, :2].min(0), polygon.min(0), atol=4e-3)
        np.testing.assert_allclose(v[:, :2].max(0), polygon.max(0), atol=4e-3)
