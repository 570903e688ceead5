"""A non-finite loss stops training: status ``diverged`` in result.json, a message naming the
step and the batch's samples, and no checkpoint with non-finite weights."""

import json
import re

import pytest
import torch
from training_fixtures import compose_cfg, ggcnn_schedule

from pegg.errors import EXIT_DIVERGED, TrainingDiverged
from pegg.losses import build_loss
from pegg.training.run import train

STEPS_PER_EPOCH = 3


@pytest.fixture(scope="module")
def jacquard_root(small_jacquard_root):
    return small_jacquard_root


def schedule(root, out, *extra):
    return ggcnn_schedule(root, out, STEPS_PER_EPOCH, *extra)


def checkpoints_are_finite(folder):
    for path in folder.glob("*.ckpt"):
        state = torch.load(path, map_location="cpu", weights_only=True)
        assert all(torch.isfinite(w).all() for w in state["state_dict"].values()), path


class NanFromTrainingCall:
    """The loss, made NaN from its ``first``-th training call on (0-based)."""

    def __init__(self, loss, first):
        self.loss, self.first, self.calls = loss, first, 0

    def __call__(self, pred, target):
        total, terms = self.loss(pred, target)
        if torch.is_grad_enabled():
            self.calls += 1
            if self.calls > self.first:
                total = total * float("nan")
        return total, terms


def test_a_huge_learning_rate_stops_the_run_as_diverged(jacquard_root, tmp_path):
    cfg = compose_cfg("train", schedule(jacquard_root, tmp_path, "module.lr=1e12"))
    with pytest.raises(TrainingDiverged, match=r"non-finite loss .* at global step \d+") as caught:
        train(cfg)
    assert caught.value.exit_status == EXIT_DIVERGED == 3
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["status"] == "diverged" and "non-finite loss" in result["error"]
    assert "NaN" not in (tmp_path / "result.json").read_text()
    checkpoints_are_finite(tmp_path / "checkpoints")


def test_a_nan_loss_keeps_the_last_finite_epoch_and_names_the_step_and_samples(
    jacquard_root, tmp_path, monkeypatch
):
    nan_step = 2 * STEPS_PER_EPOCH  # the first step of epoch 2
    monkeypatch.setattr(
        "pegg.training.module.build_loss",
        lambda **options: NanFromTrainingCall(build_loss(**options), nan_step),
    )
    cfg = compose_cfg("train", schedule(jacquard_root, tmp_path, "trainer.max_epochs=4"))
    with pytest.raises(TrainingDiverged) as caught:
        train(cfg)
    message = caught.value.one_line()
    sample = r"\d+ \(\d+_obj\d\)"  # position (Jacquard sample name)
    expected = rf"in training at global step {nan_step} \(epoch 2, samples {sample}, {sample}\)"
    assert re.search(expected, message), message
    last = torch.load(tmp_path / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)
    assert (last["epoch"], last["global_step"]) == (1, nan_step)  # not overwritten
    checkpoints_are_finite(tmp_path / "checkpoints")
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["status"] == "diverged" and result["error"] == message
    assert result["last_checkpoint"] == str(tmp_path / "checkpoints" / "last.ckpt")
