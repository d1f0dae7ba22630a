"""stamo.Planner: a shipped bundle planned in process from numpy images."""
import numpy as np
import pytest


@pytest.fixture(scope="module")
def reach(stamo, source_dir):
    return stamo.Planner(str(source_dir / "models" / "reach"))


@pytest.fixture(scope="module")
def images(stamo, source_dir):
    d = source_dir / "examples" / "data"
    return stamo.read_image(str(d / "reach_start.png")), stamo.read_image(str(d / "reach_goal.png"))


def test_read_image_gives_h_w_3_uint8(images):
    start, _ = images
    assert start.dtype == np.uint8 and start.ndim == 3 and start.shape[2] == 3


def test_plan_from_numpy_images_gives_bounded_actions_status_timings_confidence(reach, images):
    r = reach.plan(*images)
    assert r.status == "ok" and r.ok and bool(r), r.message
    assert r.actions.dtype == np.float64
    assert r.actions.shape[1] == reach.action_dim and r.actions.shape[0] > 0
    assert r.actions.shape[0] % r.chunk == 0 and r.chunk == reach.chunk
    assert np.all(r.actions >= reach.action_low - 1e-9) and np.all(r.actions <= reach.action_high + 1e-9)
    assert 0.0 <= r.confidence <= 1.0
    assert set(r.timings) == {"encode_ms", "path_ms", "head_ms", "refine_ms", "search_ms", "total_ms"}
    assert r.timings["total_ms"] > 0
    k = r.actions.shape[0] // r.chunk
    assert r.waypoints.shape == (k + 1, reach.tokens, reach.dim) and r.waypoints.dtype == np.float32


def test_waypoints_start_at_the_encoded_start_and_end_at_the_goal(reach, images):
    r = reach.plan(*images)
    np.testing.assert_array_equal(r.waypoints[0], reach.encode(images[0]))
    np.testing.assert_array_equal(r.waypoints[-1], reach.encode(images[1]))


def test_plan_equals_plan_latent_of_the_encoded_images(reach, images):
    a = reach.plan(*images, seed=3)
    b = reach.plan_latent(reach.encode(images[0]), reach.encode(images[1]), seed=3)
    np.testing.assert_array_equal(a.actions, b.actions)


def test_options_reach_the_planner(reach, images):
    one = reach.plan(*images, path_planner="none", max_waypoints=1)
    assert one.ok and one.actions.shape[0] == one.chunk and one.mode == "straight"


def test_unknown_head_is_a_value_error_or_status_with_the_cpp_message(reach, images):
    try:
        r = reach.plan(*images, head="no-such-head")
    except ValueError as e:
        assert "no-such-head" in str(e)
    else:
        assert not r.ok and "no-such-head" in r.message


def test_unknown_path_planner_or_search_is_an_invalid_input_status_naming_it(reach, images):
    r = reach.plan(*images, path_planner="astar")
    assert r.status == "invalid_input" and "unknown path planner 'astar'" in r.message
    r = reach.plan_latent(reach.encode(images[0]), reach.encode(images[1]), search="mppi")
    assert r.status == "invalid_input" and "unknown search 'mppi' (none, cem)" in r.message


def test_float_image_raises_value_error_naming_the_dtype(reach, images):
    with pytest.raises(ValueError, match="uint8.*float32"):
        reach.plan(images[0].astype(np.float32), images[1])


def test_gray_image_raises_value_error_naming_the_shape(reach, images):
    with pytest.raises(ValueError, match=r"goal: expected an H x W x 3 RGB array, got shape \(64 x 64\)"):
        reach.plan(images[0], np.zeros((64, 64), np.uint8))


def test_non_contiguous_image_plans_like_its_copy(reach, images):
    flipped = images[0][:, ::-1, :]
    a = reach.plan(flipped, images[1])
    b = reach.plan(np.ascontiguousarray(flipped), images[1])
    np.testing.assert_array_equal(a.actions, b.actions)


def test_missing_bundle_raises_with_the_cpp_message(stamo, tmp_path):
    missing = tmp_path / "no-bundle"
    with pytest.raises(RuntimeError, match=r"bundle directory '.*no-bundle' does not exist"):
        stamo.Planner(str(missing))


def test_unreadable_image_file_raises_value_error(stamo, tmp_path):
    with pytest.raises(ValueError, match="cannot read an image from '.*missing.png': cannot open it"):
        stamo.read_image(str(tmp_path / "missing.png"))
    (tmp_path / "text.png").write_text("not an image")
    with pytest.raises(ValueError, match="text.png' is not a PNG/JPEG image"):
        stamo.read_image(str(tmp_path / "text.png"))
