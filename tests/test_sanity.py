"""Specification of ``pegg.sanity``: each input-sanity rule trips on the user mistake it is for
and stays quiet on a good frame.

The frames are rendered by ``pegg.world`` (a cluttered table seen from 55 cm at 640x480, the
stereo sensor model's depth with its noise and holes); the "other camera" frame is the same
scene's depth from a camera 4 cm to the side.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pegg.camera import PinholeCamera
from pegg.sanity import (
    RULES,
    SanityError,
    check_depth_distance,
    check_edge_alignment,
    check_field_of_view,
    check_focal_aspect,
    check_frame,
    check_principal_point,
)

SIZE = (640, 480)


@pytest.fixture(scope="module")
def scene():
    """``(rgb, stereo depth, camera, depth of a camera 4 cm to the side)`` of one scene."""
    from pegg.world import TabletopWorld, sense
    from pegg.world.camera import (
        RENDERER_AXIS_SHIFT,
        Light,
        RenderCamera,
        look_at_view_matrix,
    )

    light = Light((0.3, 0.2, 0.93), (1.0, 1.0, 1.0), 2.0, 0.5, 0.5, 0.1, False)
    render_camera = RenderCamera.from_fov(*SIZE, 50.0, 0.55)
    with TabletopWorld() as world:
        world.render_scene(
            np.random.default_rng(3), render_camera, 5, "mixed", "cluttered", (0.3, 0.0)
        )
        frame = world.render(render_camera, render_camera.view_matrix(), light)
        side = world.render(
            render_camera, look_at_view_matrix([0.04, 0, 0.55], [0.04, 0, 0], [0, 1, 0]), light
        )
    camera = render_camera.pinhole.shifted(*RENDERER_AXIS_SHIFT)
    depth = sense("stereo", frame.depth, camera.fx, np.random.default_rng(0), frame.rgb)
    return frame.rgb, depth, camera, side.depth


def test_a_good_rendered_frame_trips_no_rule(scene):
    rgb, depth, camera, _ = scene
    assert check_frame(rgb, depth, camera) == []
    assert check_frame(rgb, depth, camera, strict=True) == []


def test_centimetre_slip_in_the_depth_scale_names_the_factor(scene):
    _, depth, _, _ = scene
    line = check_depth_distance(depth * 10)  # --depth-scale 0.01 on millimetre depth
    assert line is not None and "implausibly far" in line
    assert "10x too large" in line and "0.001" in line


def test_metre_depth_read_as_millimetres_names_the_factor(scene):
    _, depth, _, _ = scene
    line = check_depth_distance(depth * 0.001)
    assert line is not None and "implausibly near" in line and "1000x too small" in line


def test_swapped_principal_point_is_named_as_swapped(scene):
    _, _, camera, _ = scene
    assert check_principal_point(camera) is None
    line = check_principal_point(replace(camera, cx=camera.cy, cy=camera.cx))
    assert line is not None and "cx and cy look swapped" in line


def test_intrinsics_of_another_resolution_give_the_scale_factor():
    half = PinholeCamera(640, 480, 300.0, 300.0, 159.5, 119.5)  # a 320x240 camera's values
    line = check_principal_point(half)
    assert line is not None and "centre of a 320x240 image" in line and "by 2" in line


def test_swapped_focal_lengths_of_a_resized_frame_are_named():
    # 1280x720 (square pixels, f = 900) resized to 640x480: fx = 450, fy = 600
    resized = PinholeCamera(640, 480, 450.0, 600.0, 319.5, 239.5)
    assert check_focal_aspect(resized) is None
    line = check_focal_aspect(replace(resized, fx=600.0, fy=450.0))
    assert line is not None and "look swapped" in line
    square = PinholeCamera(640, 480, 600.0, 610.0, 319.5, 239.5)  # within 5 %
    assert check_focal_aspect(square) is None


def test_a_focal_length_of_an_impossible_field_of_view_is_named(scene):
    _, _, camera, _ = scene
    assert check_field_of_view(camera) is None
    narrow = check_field_of_view(replace(camera, fx=camera.fx * 10, fy=camera.fy * 10))
    assert narrow is not None and "implausibly narrow" in narrow
    wide = check_field_of_view(replace(camera, fx=camera.fx / 5, fy=camera.fy / 5))
    assert wide is not None and "implausibly wide" in wide


def test_depth_of_another_camera_is_found_by_its_edges(scene):
    rgb, depth, _, other = scene
    assert check_edge_alignment(rgb, depth) is None
    line = check_edge_alignment(rgb, other)
    assert line is not None and "registered images of one camera" in line
    # the side camera sees the scene 4 cm (about 40 px at 640 px) to the other side
    columns = int(line.split(" rows, ")[1].split(" columns")[0])
    assert 20 <= abs(columns) <= 60


def test_colour_shifted_against_its_depth_is_found(scene):
    rgb, depth, _, _ = scene
    assert check_edge_alignment(np.roll(rgb, 24, axis=1), depth) is not None


def test_a_depth_without_edges_is_not_judged(scene):
    rgb, _, _, _ = scene
    assert check_edge_alignment(rgb, np.full(rgb.shape[:2], 0.55, np.float32)) is None


def test_strict_mode_raises_every_line_and_skip_leaves_a_rule_out(scene):
    rgb, depth, camera, _ = scene
    wrong = replace(camera, cx=camera.cy, cy=camera.cx)
    lines = check_frame(rgb, depth * 10, wrong)
    assert len(lines) == 2
    with pytest.raises(SanityError) as error:
        check_frame(rgb, depth * 10, wrong, strict=True)
    assert error.value.report().startswith("pegg: input sanity: depth: the median depth")
    assert "cx and cy look swapped" in str(error.value)
    assert check_frame(rgb, depth * 10, wrong, skip=["depth_distance", "principal_point"]) == []
    with pytest.raises(Exception, match="unknown rule"):
        check_frame(rgb, depth, camera, skip=["colour_order"])


def test_rules_whose_input_is_missing_are_not_run(scene):
    rgb, depth, camera, _ = scene
    assert check_frame(None, depth * 10, None) != []
    assert check_frame(rgb, None, replace(camera, cx=camera.cy, cy=camera.cx)) != []
    assert set(RULES) == {
        "depth_distance",
        "principal_point",
        "focal_aspect",
        "field_of_view",
        "edge_alignment",
    }


def test_warn_frame_warns_raises_or_stays_off_by_mode(scene):
    from pegg.sanity import SanityWarning, warn_frame

    rgb, depth, camera, _ = scene
    with pytest.warns(SanityWarning, match="10x too large"):
        assert len(warn_frame(rgb, depth * 10, camera, "warn")) == 1
    assert warn_frame(rgb, depth * 10, camera, "off") == []
    with pytest.raises(SanityError):
        warn_frame(rgb, depth * 10, camera, "strict")
    with pytest.raises(Exception, match="expected one of off, warn, strict"):
        warn_frame(rgb, depth, camera, "loud")


def test_the_predictor_checks_its_inputs_when_asked(scene):
    import warnings

    from pegg.inference import GraspPredictor
    from pegg.models import build_model

    rgb, depth, _, _ = scene
    predictor = GraspPredictor(build_model("ggcnn2", in_channels=4), input_size=64)
    with pytest.raises(SanityError, match="implausibly far"):
        predictor.predict(rgb, depth * 10, sanity="strict")
    with warnings.catch_warnings():
        warnings.simplefilter("error", category=UserWarning)
        warnings.filterwarnings("ignore", message="no intrinsics")
        found = predictor.predict(rgb, depth, sanity="strict", colour_order="rgb")
        assert found.grasps is not None


def test_the_predictor_warns_by_default_and_stays_quiet_when_off(scene):
    import warnings

    from pegg.inference import GraspPredictor
    from pegg.models import build_model
    from pegg.sanity import SanityWarning

    rgb, depth, _, _ = scene
    predictor = GraspPredictor(build_model("ggcnn2", in_channels=1), "torch", input_size=64)
    with pytest.warns(SanityWarning, match="10x too large"):
        predictor.predict(rgb, depth * 10)
    with warnings.catch_warnings():
        warnings.simplefilter("error", category=SanityWarning)
        warnings.filterwarnings("ignore", message="no intrinsics")
        predictor.predict(rgb, depth * 10, sanity="off")
        predictor.predict(rgb, depth)


def test_colour_without_its_order_is_warned_once_and_refused_when_strict(scene):
    import warnings

    from pegg.inference import GraspPredictor
    from pegg.models import build_model
    from pegg.sanity import ColourOrderWarning

    rgb, depth, _, _ = scene
    predictor = GraspPredictor(build_model("ggcnn2", in_channels=4), input_size=64)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        predictor.predict(rgb, depth)
        predictor.predict(rgb, depth)
    lines = [str(w.message) for w in caught if w.category is ColourOrderWarning]
    assert len(lines) == 1 and "colour_order='bgr' for an image from cv2.imread" in lines[0]
    with pytest.raises(SanityError, match="colour_order not given"):
        predictor.predict(rgb, depth, sanity="strict")
    with pytest.raises(Exception, match="colour_order='brg': expected one of rgb, bgr"):
        predictor.predict(rgb, depth, colour_order="brg")
    with pytest.raises(Exception, match="colour_order='RGB': expected one of rgb, bgr"):
        GraspPredictor(build_model("ggcnn2", in_channels=4), input_size=64, colour_order="RGB")
    depth_only = GraspPredictor(build_model("ggcnn2", in_channels=1), input_size=64)
    with warnings.catch_warnings():
        warnings.simplefilter("error", category=ColourOrderWarning)
        warnings.filterwarnings("ignore", message="no intrinsics")
        depth_only.predict(rgb, depth, sanity="strict")  # a depth network reads no colour


def test_bgr_colour_stated_gives_the_grasps_of_its_rgb_frame(scene):
    import warnings

    import torch

    from pegg.inference import GraspPredictor
    from pegg.models import build_model

    rgb, depth, _, _ = scene
    torch.manual_seed(0)
    network = build_model("ggcnn2", in_channels=3).eval()
    stated = GraspPredictor(network, input_size=64, modality="rgb", k=3)
    given = GraspPredictor(network, input_size=64, modality="rgb", k=3, colour_order="bgr")
    bgr = np.ascontiguousarray(rgb[..., ::-1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        want = stated.predict(rgb, depth, colour_order="rgb")
        for got in (
            stated.predict(bgr, depth, colour_order="bgr"),
            given.predict(bgr, depth),  # the predictor's stated order
        ):
            assert torch.equal(got.maps[0], want.maps[0])
            assert np.array_equal(got.grasps.centres, want.grasps.centres)
        assert not torch.equal(stated.predict(bgr, depth, colour_order="rgb").maps[0], want.maps[0])
    assert bgr[0, 0, 0] == rgb[0, 0, 2]  # the caller's array is left as it was


@pytest.mark.parametrize(
    "change", [{"fx": 0.0}, {"fy": -5.0}, {"cx": float("nan")}, {"fx": float("inf")}]
)
def test_intrinsics_that_are_no_camera_are_left_to_the_intrinsics_check(scene, change):
    rgb, depth, camera, _ = scene
    assert check_frame(rgb, depth, replace(camera, **change)) == []
