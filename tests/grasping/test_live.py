"""The viewer server in-process: scene construction, updates, GUI callbacks, bad input."""

import pytest

from grasping.live import LiveApp, LiveConfig


@pytest.fixture(scope="module")
def app():
    app = LiveApp(LiveConfig(port=0, objects=2, seed=1))
    app.estimator_in.value = "oracle"
    app.speed = 8.0
    app.wait_idle()
    yield app
    app.stop()


def _run(app, action):
    app.actions.put(action)
    app.wait_idle()


def test_scene_is_built_with_robot_and_objects(app):
    assert app.view.scene is not None
    assert len(app.world.objects) == 2
    assert app.server.get_port() > 0


def test_perceive_draws_overlays(app):
    _run(app, "perceive")
    assert "perceived 2 objects" in app.status.content
    assert app.rgb_img.image.shape[2] == 3 and app.rgb_img.image.std() > 5


def test_perceiving_with_the_detector_shows_its_masks_and_labels(app):
    app.estimator_in.value, app.masks_in.value = "geometric", "detector"
    _run(app, "perceive")
    assert "detector masks" in app.status.content
    assert app.episode.last_perception["masks"] == "detector"
    tinted = app.mask_img.image.astype(int) - app.rgb_img.image.astype(int)
    assert (abs(tinted) > 0).any() == bool(app.episode.last_detections)
    app.estimator_in.value = "oracle"


def test_pick_updates_the_counters(app):
    _run(app, "pick")
    assert app.counters["attempted"] == 1
    assert "picked" in app.status.content or "_" in app.status.content  # a named result


@pytest.mark.parametrize("objects, categories, message", [
    (0, "", "objects must be 1-12"), (50, "", "objects must be 1-12"),
    (2, "mug,teapot", "unknown category 'teapot'")])
def test_bad_gui_values_show_their_reason_and_keep_serving(app, objects, categories, message):
    app.objects_in.value, app.categories_in.value = objects, categories
    _run(app, "new")
    assert message in app.status.content
    assert app.worker.is_alive()
    app.objects_in.value, app.categories_in.value = 2, ""


def test_an_object_without_a_grasp_shows_its_candidates_coloured_by_why(app):
    import numpy as np

    from grasping.belief import ObjectBelief
    from grasping.live import REFUSAL_COLOURS

    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # canonical y up: standing
    T[:3, 3] = [0.5, 0.0, 0.06]
    drum = ObjectBelief(7, "can", T, np.array([0.13, 0.12, 0.13]))  # wider than the hand
    _run(app, "perceive")
    shown = {}
    app.view.show_grasps = lambda name, poses, chosen=None, colours=None: shown.update(
        poses=poses, chosen=chosen, colours=colours)
    app._show_plan(drum, [], None)
    assert shown["chosen"] is None and len(shown["poses"]) == 32
    assert set(shown["colours"]) == {REFUSAL_COLOURS["too_wide"]}
    assert "no grasp; refused: too_wide 32" in app.status.content
