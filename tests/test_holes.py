"""Specification of the depth hole rule (``pegg.data.holes``): ``fill`` or ``keep``, recorded in a
training run's config, read back for each network, and applied alike by the loader and the
predictor."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from datasets_fixtures import jacquard_line, write_jacquard_sample

from pegg.data.holes import apply_hole_rule, fill_holes
from pegg.data.jacquard import JacquardDataset
from pegg.data.prepared import PreparedSettings
from pegg.errors import ConfigError
from pegg.inference import GraspPredictor
from pegg.inference.predictor import prepare_input
from pegg.training.checkpoint import card_from_config, read_card


def holed_ramp() -> tuple[np.ndarray, np.ndarray]:
    """A 48 px depth ramp (0.5-0.69 m) and the same with a 6 x 6 hole of zeros and a NaN."""
    ramp = (0.5 + 0.004 * np.mgrid[:48, :48][1]).astype(np.float32)
    holed = ramp.copy()
    holed[20:26, 10:16] = 0.0
    holed[5, 40] = np.nan
    return ramp, holed


def test_keep_sets_every_hole_to_zero_and_fill_inpaints_them():
    ramp, holed = holed_ramp()
    kept = apply_hole_rule(holed, "keep")
    assert kept[5, 40] == 0.0 and (kept[20:26, 10:16] == 0).all()
    np.testing.assert_array_equal(kept[holed > 0], holed[holed > 0])
    np.testing.assert_array_equal(apply_hole_rule(holed, "fill"), fill_holes(holed))
    for rule in ("fill", "keep"):  # an image without holes is the same array under both
        assert apply_hole_rule(ramp, rule) is ramp
    with pytest.raises(ValueError, match=r"holes='zero': expected one of fill, keep"):
        apply_hole_rule(ramp, "zero")
    for rule in ("fill", "keep"):  # nothing to read under either rule: an error, not zeros
        with pytest.raises(ValueError, match=r"the depth image has no valid \(positive\) pixel"):
            apply_hole_rule(np.zeros((4, 4), np.float32), rule)


def test_the_loader_reads_stereo_depth_under_either_rule(tmp_path):
    ramp, holed = holed_ramp()
    paths = write_jacquard_sample(
        tmp_path, "p", "o", 0, [jacquard_line(24, 24, 0, 12, 4)], 48, ramp
    )
    assert cv2.imwrite(str(paths["stereo"]), holed)
    kept = JacquardDataset(tmp_path, 48, depth="stereo", holes="keep").load_depth(0)
    np.testing.assert_array_equal(kept, apply_hole_rule(holed, "keep"))
    filled = JacquardDataset(tmp_path, 48, depth="stereo").load_depth(0)  # fill by default
    np.testing.assert_array_equal(filled, fill_holes(holed))
    with pytest.raises(ConfigError, match=r"data.holes: holes='none': expected one of"):
        JacquardDataset(tmp_path, 48, depth="stereo", holes="none")


def test_a_prepared_dataset_of_the_keep_rule_lives_apart():
    fill = PreparedSettings("jacquard", 96, "rgbd", "stereo", "fill")
    keep = PreparedSettings("jacquard", 96, "rgbd", "stereo", "keep")
    assert fill.tag == "jacquard-96-rgbd-stereo" and keep.tag == "jacquard-96-rgbd-stereo-holes"
    assert fill.record()["holes"] == "fill" and keep.record()["holes"] == "keep"


HPARAMS = {"model": {"name": "ggcnn"}, "modality": "d", "input_size": 96}


@pytest.mark.parametrize(
    ("data", "rule"),
    [
        ({"depth": "stereo", "holes": "fill"}, "fill"),
        ({"depth": "stereo", "holes": "keep"}, "keep"),
        ({"depth": "stereo"}, "keep"),  # a config without the key: holes were left at zero
        ({"depth": "perfect"}, "fill"),  # no holes to keep
        ({"root": "cornell"}, "fill"),
    ],
)
def test_a_card_made_from_a_training_config_takes_its_hole_rule(data, rule):
    assert card_from_config(HPARAMS, {"data": data}).holes == rule
    assert card_from_config(HPARAMS, None).holes == "fill"  # no config: imported weights


def test_shipped_networks_and_unknown_sources():
    assert read_card("pretrained:sim_pegg_rgbd").holes == "keep"  # trained on stereo holes at 0
    assert read_card("pretrained:real_pegg_rgbd").holes == "fill"
    predictor = GraspPredictor("pretrained:sim_ggcnn2_rgbd")
    assert predictor.holes == "keep"
    assert GraspPredictor("pretrained:sim_ggcnn2_rgbd", holes="fill").holes == "fill"
    assert GraspPredictor(predictor.network.net, modality="rgbd", input_size=96).holes == "fill"


def test_the_predictor_input_follows_its_rule():
    # the hole's pixels: zero depth minus the image mean under keep, the inpainted ramp under fill
    _, holed = holed_ramp()
    rgb = np.zeros((48, 48, 3), np.uint8)
    kept, _ = prepare_input(rgb, holed, "rgbd", 48, "keep")
    filled, _ = prepare_input(rgb, holed, "rgbd", 48, "fill")
    zeroed = apply_hole_rule(holed, "keep")
    np.testing.assert_allclose(kept[0, 0], np.clip(zeroed - zeroed.mean(), -1, 1), atol=1e-6)
    assert float(kept[0, 0, 22, 12]) < -0.5 < float(filled[0, 0, 22, 12])
