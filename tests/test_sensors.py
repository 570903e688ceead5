"""Specification of the depth sensor models (``pegg.world.sensor``) by their signatures on
synthetic depth images, of the realistic scene styles and of the presets that use them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pegg.cli.synth import build_parser
from pegg.data.synthetic import generate_dataset
from pegg.data.synthetic.generator import PRESETS, TRAINING_SENSORS, format_camera, make_scene
from pegg.data.synthetic.style_options import preset_defaults, style_from_arguments
from pegg.world import SENSORS, SceneStyle, TabletopWorld, sense, stereo_depth
from pegg.world.sensor import active_stereo_depth, industrial_depth, structured_light_depth
from pegg.world.textures import STYLED_TABLES, styled_texture

FX = 300.0
TABLE, BOX = 0.7, 0.5  # metres
ROWS, COLS = slice(30, 70), slice(40, 80)  # the box's pixels


def _box_scene() -> np.ndarray:
    """A 100x120 table at 0.7 m with a box top at 0.5 m on rows 30-69, columns 40-79."""
    depth = np.full((100, 120), TABLE, np.float32)
    depth[ROWS, COLS] = BOX
    return depth


def _rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def test_every_sensor_keeps_shape_and_type_and_marks_holes_zero():
    depth = _box_scene()
    for name in SENSORS:
        out = sense(name, depth, FX, _rng(), np.full((*depth.shape, 3), 128, np.uint8))
        assert out.shape == depth.shape and out.dtype == np.float32, name
        valid = out[out > 0]
        assert valid.min() > 0.45 and valid.max() < 0.75, name


def test_perfect_is_the_rendered_depth():
    depth = _box_scene()
    assert np.array_equal(sense("perfect", depth, FX, _rng()), depth)


def test_stereo_by_name_is_the_original_model():
    depth = _box_scene()
    assert np.array_equal(sense("stereo", depth, FX, _rng(3)), stereo_depth(depth, FX, _rng(3)))


def test_unknown_sensor_names_the_choices():
    with pytest.raises(ValueError, match="structured_light"):
        sense("lidar", _box_scene(), FX, _rng())


@pytest.mark.parametrize("side", ["right", "left"])
def test_structured_light_shadows_lie_beside_edges_away_from_the_projector(side):
    # shadow width fx * b * (1/0.5 - 1/0.7) = 300 * 0.075 * 0.571 = 12.9 px
    out = structured_light_depth(_box_scene(), FX, _rng(), projector_side=side, speckle_rate=0)
    left = out[ROWS, 29:38] == 0  # 2-11 px left of the box
    right = out[ROWS, 82:91] == 0  # 2-11 px right of it
    shadowed, lit = (left, right) if side == "right" else (right, left)
    assert shadowed.mean() == 1.0
    assert lit.mean() < 0.02
    assert (out[ROWS, 17:25] == 0).mean() < 0.02  # beyond the shadow: lit table


def _depth_step(z: float) -> float:
    """Median spacing of the distinct depths of a plane sloping 2 cm around ``z``."""
    depth = np.tile(np.linspace(z - 0.01, z + 0.01, 400, dtype=np.float32), (60, 1))
    out = structured_light_depth(depth, FX, _rng(), edge_dropout=0, speckle_rate=0)
    return float(np.median(np.diff(np.unique(out[out > 0]))))


def test_structured_light_depth_steps_grow_with_the_square_of_distance():
    near, far = _depth_step(0.4), _depth_step(0.9)
    # z^2 q / (native fx b) = z^2 * 0.125 / (580 * 0.075): 0.46 mm at 0.4 m, 2.33 mm at 0.9 m
    assert near == pytest.approx(0.4**2 * 0.125 / 43.5, rel=0.1)
    assert far == pytest.approx(0.9**2 * 0.125 / 43.5, rel=0.1)
    assert far / near == pytest.approx((0.9 / 0.4) ** 2, rel=0.15)


def test_active_stereo_puts_flying_pixels_between_foreground_and_background_at_edges():
    depth = _box_scene()
    out = active_stereo_depth(depth, FX, _rng(), hole_fraction=0)
    between = (out > BOX + 0.02) & (out < TABLE - 0.02)
    assert between.sum() >= 40  # of about 2 * (40 + 40) edge pixels not in the shadow
    rows, cols = np.nonzero(between)
    near_edge = (np.minimum(abs(cols - 40), abs(cols - 79)) <= 4) | (
        np.minimum(abs(rows - 30), abs(rows - 69)) <= 4
    )
    assert near_edge.all()
    assert not ((depth > BOX + 0.02) & (depth < TABLE - 0.02)).any()


def test_active_stereo_fattens_the_foreground_into_the_background():
    out = active_stereo_depth(_box_scene(), FX, _rng(), hole_fraction=0, flying_rate=0)
    # the right side has no occlusion shadow: the box reaches 2 px past its edge (column 79)
    fattened = out[35:65, 80:82]
    assert ((fattened > 0) & (fattened < 0.55)).mean() == 1.0
    assert (out[35:65, 83:90] > 0.65).mean() == 1.0


def test_industrial_drops_dark_pixels_and_is_accurate_elsewhere():
    depth = np.full((80, 120), TABLE, np.float32)
    rgb = np.full((80, 120, 3), 180, np.uint8)
    rgb[:, :60] = 4  # a black half
    out = industrial_depth(depth, FX, _rng(), rgb=rgb)
    dark, bright = out[:, :60], out[:, 60:]
    assert (dark == 0).mean() > 0.5
    assert (bright == 0).mean() == 0.0
    assert np.std(bright - TABLE) < 0.0004  # 0.2 mm noise
    assert (dark[dark > 0] - TABLE).std() < 0.0004


def test_industrial_loses_the_highlights_of_shiny_objects():
    depth = np.full((40, 40), TABLE, np.float32)
    rgb = np.full((40, 40, 3), 120, np.uint8)
    rgb[10:20, 10:20] = 250  # a specular highlight
    shiny = np.zeros((40, 40), bool)
    shiny[5:25, 5:25] = True
    out = industrial_depth(depth, FX, _rng(), rgb=rgb, shiny=shiny, shiny_dropout=0)
    assert (out[10:20, 10:20] == 0).all()
    assert (out[~shiny] > 0).all()


def test_styled_tables_have_their_look():
    luminance = {name: styled_texture(_rng(1), 64, name).mean() for name in STYLED_TABLES}
    assert luminance["dark"] < 60 < luminance["metal"]
    saturated = styled_texture(_rng(1), 64, "saturated").astype(float)
    assert (saturated.max(-1) - saturated.min(-1)).mean() > 80


def test_style_refuses_unknown_names_and_ranges():
    with pytest.raises(ValueError, match="sensor must be one of"):
        SceneStyle(sensors=("sonar",))
    with pytest.raises(ValueError, match="table style must be one of"):
        SceneStyle(tables=("marble",))
    with pytest.raises(ValueError, match="field of view"):
        SceneStyle(fov_y_deg=(10.0, 50.0))


def test_procedural_families_are_labelled():
    with TabletopWorld() as world:
        for object_set in ("tools", "household"):
            sample = make_scene(
                world, format_camera("jacquard", 128), 1, 0, (2, 2), "plain", object_set
            )
            assert len(sample.labels.positives) > 0
            families = {"tools": {"tool", "clamp"}, "household": {"flat", "bottle", "can", "toy"}}
            assert set(sample.scene.objects) <= families[object_set]


def test_realistic_preset_renders_and_records_its_sensors_and_scale(tmp_path):
    preset = {k: v for k, v in PRESETS["realistic"].items() if k not in ("fmt", "size")}
    generate_dataset("jacquard", tmp_path, 2, size=96, progress=False, **preset)
    camera = json.loads((tmp_path / "camera.json").read_text())
    manifest = json.loads((tmp_path / "pegg_synth.json").read_text())
    assert manifest["style"]["sensors"] == list(TRAINING_SENSORS)
    assert camera["style"] == manifest["style"]
    assert [s["index"] for s in camera["scenes"]] == [0, 1]
    for scene in camera["scenes"]:
        assert scene["sensor"] in TRAINING_SENSORS
        assert 0.35 <= scene["camera_height_m"] <= 0.8
        assert 35.0 <= scene["fov_y_deg"] <= 55.0
        fx = 48 / np.tan(np.radians(scene["fov_y_deg"]) / 2)
        assert scene["fx"] == pytest.approx(fx)
        assert scene["metres_per_pixel"] == pytest.approx(scene["camera_height_m"] / fx)


def test_flags_override_a_preset_style():
    parser = build_parser()
    preset = dict(PRESETS["transfer_table"])
    preset.pop("fmt")
    parser.set_defaults(**preset_defaults(preset))
    args = parser.parse_args(["--sensor", "active_stereo,perfect", "--bin", "0"])
    style = style_from_arguments(args)
    assert style.sensors == ("active_stereo", "perfect") and style.bin_probability == 0.0
    assert style.tables == ("metal", "light")
    assert args.camera_heights == (0.35, 0.8) and args.tilt == 15.0
    assert style_from_arguments(build_parser().parse_args([])) is None


def test_cornell_sl_is_cornell_through_structured_light_from_kinect_height():
    preset, cornell = PRESETS["cornell_sl"], PRESETS["cornell"]
    assert {k: preset[k] for k in cornell} == cornell
    assert preset["style"].sensors == ("structured_light",)
    assert preset["views"].heights_m == (0.6, 0.7)
    pinhole = format_camera("cornell", 0).pinhole
    hfov = 2 * np.degrees(np.arctan(pinhole.width / 2 / pinhole.fx))
    assert 55.0 < hfov < 60.0
