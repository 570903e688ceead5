"""``eval.py jacquard_output=true``: the lineage's Jacquard simulated-grasp-trial file, in the
original image's pixels and Jacquard's angle sign for every input size, parsed back to the
grasps the evaluation detected; refused for other data and with augmentation."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
import torch
from datasets_fixtures import make_jacquard
from hydra import compose, initialize_config_dir
from torch import nn

from pegg.cli.common import CONFIG_DIR
from pegg.data.jacquard import format_jacquard_grasps, read_jacquard_grasps
from pegg.encoding import OPENING_SCALE
from pegg.evaluation import JACQUARD_OUTPUT, evaluate
from pegg.geometry import Grasps
from pegg.models import GraspMaps, registry
from pegg.training.checkpoint import save_checkpoint
from pegg.training.checks import ConfigError
from pegg.training.module import GraspModule

SIDE = 96  # the test images' side (the real dataset's is 1024)
ANGLE_DEG = 30.0  # anticlockwise on screen
OPENING_ORIGINAL = 24.0  # px of the original image


class BlobNet(nn.Module):
    """A network whose best grasp is known: one quality peak at (3/8, 1/2) of the image, angle
    30 degrees, opening 24 original pixels, whatever the input size."""

    input_multiple = 1

    def __init__(self, in_channels: int = 4) -> None:
        super().__init__()
        self.gain = nn.Parameter(torch.ones(()))

    def forward(self, x: torch.Tensor) -> GraspMaps:
        batch, _, h, w = x.shape
        rows, cols = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
        blob = torch.exp(-((rows - 3 * h // 8) ** 2 + (cols - w // 2) ** 2) / (2 * (h / 16) ** 2))
        full = torch.ones(batch, 1, h, w)
        two_theta = math.radians(2 * ANGLE_DEG)
        opening = OPENING_ORIGINAL * h / SIDE / OPENING_SCALE
        return GraspMaps(
            self.gain * blob.expand(batch, 1, h, w),
            full * math.cos(two_theta),
            full * math.sin(two_theta),
            full * opening,
        )


@pytest.fixture
def blob_model(monkeypatch):
    monkeypatch.setitem(registry._REGISTRY, "blob", BlobNet)


@pytest.fixture(scope="module")
def jacquard_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("jacquard")
    make_jacquard(root, count=20, size=SIDE, objects=4)
    return root


def run_eval(tmp_path, root, input_size, *overrides, pictures=1, submission=True):
    """``evaluate`` of the blob network at ``input_size`` on ``root`` (Jacquard layout) into
    ``tmp_path/eval``: ``pictures`` pictures, the Jacquard submission file if ``submission``."""
    ckpt = tmp_path / "blob.ckpt"
    module = GraspModule({"name": "blob", "in_channels": 4}, input_size=input_size)
    save_checkpoint(module, ckpt, overwrite=True)
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(
            "eval",
            [
                f"ckpt_path={ckpt}",
                "data=jacquard",
                f"data.root={root}",
                "data.num_workers=0",
                f"paths.output_dir={tmp_path / 'eval'}",
                f"num_pictures={pictures}",
                f"jacquard_output={str(submission).lower()}",
                *overrides,
            ],
        )
    return evaluate(cfg)


@pytest.mark.parametrize("input_size", [64, 80, 96])
def test_submission_is_in_original_pixels_and_jacquard_angles_for_every_input_size(
    input_size, blob_model, jacquard_root, tmp_path
):
    summary = run_eval(tmp_path, jacquard_root, input_size)
    path = tmp_path / "eval" / JACQUARD_OUTPUT
    assert summary["jacquard_output"] == str(path)
    lines = path.read_text().splitlines()
    names, grasps = lines[0::2], lines[1::2]
    assert names == ["3_obj3", "4_obj3"]  # held out: the last 10 % of the files sorted by path
    # centre (3/8, 1/2) of a 96 px image = row 36, col 48; Jacquard's angle is -30 degrees
    assert grasps == ["48.00;36.00;-30.00;24.00;12.00"] * 2


def test_a_prepared_dataset_gives_the_same_submission(blob_model, jacquard_root, tmp_path):
    prepared = ["data.prepared=true", f"data.prepared_dir={tmp_path / 'prepared'}"]
    run_eval(tmp_path, jacquard_root, 64, *prepared)
    assert (tmp_path / "prepared").is_dir()  # the held-out images came from the prepared arrays
    lines = (tmp_path / "eval" / JACQUARD_OUTPUT).read_text().splitlines()
    line = "48.00;36.00;-30.00;24.00;12.00"
    assert lines == ["3_obj3", line, "4_obj3", line]


def test_submission_parses_back_to_the_detected_grasps(blob_model, jacquard_root, tmp_path):
    input_size = 80
    run_eval(tmp_path, jacquard_root, input_size)
    lines = (tmp_path / "eval" / JACQUARD_OUTPUT).read_text().splitlines()
    grasp_file = tmp_path / "grasps.txt"
    grasp_file.write_text("\n".join(lines[1::2]))
    parsed = Grasps.from_rectangles(read_jacquard_grasps(grasp_file, scale=input_size / SIDE))
    with open(tmp_path / "eval" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    detected = np.array([[float(r[k]) for k in ("row", "col", "angle_deg")] for r in rows])
    np.testing.assert_allclose(parsed.centres, detected[:, :2], atol=0.01)
    np.testing.assert_allclose(np.degrees(parsed.angles), detected[:, 2], atol=0.01)
    np.testing.assert_allclose(parsed.openings, [float(r["opening_px"]) for r in rows], atol=0.01)
    np.testing.assert_allclose(parsed.jaws, [float(r["jaw_px"]) for r in rows], atol=0.01)


def test_grasp_lines_invert_the_reader_at_any_scale(tmp_path):
    centres, angles = np.array([[10.0, 20.0], [33.3, 7.5]]), np.radians([30.0, -60.0])
    lines = format_jacquard_grasps(centres, angles, np.array([12.0, 30.0]), [6.0, 15.0], 4.0)
    assert lines == ["80.00;40.00;-30.00;48.00;24.00", "30.00;133.20;60.00;120.00;60.00"]
    path = tmp_path / "g.txt"
    path.write_text("\n".join(lines))
    back = Grasps.from_rectangles(read_jacquard_grasps(path, scale=0.25))
    np.testing.assert_allclose(back.centres, centres, atol=1e-9)
    np.testing.assert_allclose(back.angles, angles, atol=1e-9)


def test_other_datasets_are_refused(blob_model, tmp_path):
    with pytest.raises(ConfigError, match="jacquard_output=true .* needs data=jacquard .*Cornell"):
        run_eval(tmp_path, tmp_path, 64, "data=cornell")
    assert not (tmp_path / "eval").exists()


def test_augmentation_is_refused(blob_model, jacquard_root, tmp_path):
    with pytest.raises(ConfigError, match="jacquard_output=true needs data.augment=false"):
        run_eval(tmp_path, jacquard_root, 64, "data.augment=true")
    assert not (tmp_path / "eval").exists()
