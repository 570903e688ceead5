"""Specification of the shipped networks: ``pegg.models.pretrained`` and ``pretrained:<name>``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pegg.errors import CheckpointError, ConfigError
from pegg.models import shipped as shipped_module
from pegg.models.shipped import (
    PRETRAINED_DIR,
    PretrainedError,
    available_pretrained,
    pretrained,
    pretrained_sidecar,
    resolve_checkpoint,
)
from pegg.provenance import sha256_of
from pegg.training.checkpoint import check_checkpoint

SIM = ("sim_pegg_rgbd", "sim_pegg_d", "sim_ggcnn2_rgbd", "sim_grconvnet_rgbd")
REAL = ("real_pegg_rgbd", "real_pegg_d", "real_ggcnn2_rgbd", "real_grconvnet_rgbd")
SHIPPED = SIM + REAL
"""Networks the repository must ship (more may be present)."""


def _ship(root: Path, name: str, payload: bytes = b"weights") -> Path:
    path = root / f"{name}.ckpt"
    path.write_bytes(payload)
    (root / f"{name}.json").write_text(json.dumps({"name": name, "sha256": sha256_of(path)}))
    return path


def test_a_shipped_name_gives_its_checked_file(tmp_path):
    path = _ship(tmp_path, "net_a")
    assert pretrained("net_a", tmp_path) == path
    assert resolve_checkpoint("pretrained:net_a", tmp_path) == path


def test_an_unknown_name_lists_the_shipped_ones(tmp_path):
    _ship(tmp_path, "net_a")
    _ship(tmp_path, "net_b")
    with pytest.raises(PretrainedError, match=r"pretrained:nope .*one of: net_a, net_b"):
        pretrained("nope", tmp_path)


def test_a_damaged_file_says_so(tmp_path):
    path = _ship(tmp_path, "net_a")
    path.write_bytes(b"weightz")
    with pytest.raises(PretrainedError, match=r"net_a\.ckpt is damaged \(sha256"):
        pretrained("net_a", tmp_path)


def test_a_missing_file_says_so(tmp_path):
    _ship(tmp_path, "net_a").unlink()
    with pytest.raises(PretrainedError, match="missing"):
        pretrained("net_a", tmp_path)


def test_errors_are_checkpoint_errors_reported_on_one_line(tmp_path):
    with pytest.raises(CheckpointError) as info:
        pretrained("nope", tmp_path)
    assert info.value.report().startswith("pegg: checkpoint error: pretrained:nope")


def test_plain_paths_pass_through_unchecked(tmp_path):
    assert resolve_checkpoint(tmp_path / "x.ckpt") == tmp_path / "x.ckpt"
    assert resolve_checkpoint("~/x.ckpt") == Path("~/x.ckpt").expanduser()


def test_ckpt_path_takes_a_shipped_name_and_names_the_key(tmp_path, monkeypatch):
    path = _ship(tmp_path, "net_a")
    monkeypatch.setattr(shipped_module, "PRETRAINED_DIR", tmp_path)
    assert check_checkpoint("pretrained:net_a") == path
    with pytest.raises(ConfigError, match=r"ckpt_path: pretrained:nope .*one of: net_a"):
        check_checkpoint("pretrained:nope")


@pytest.mark.parametrize("name", SHIPPED)
def test_the_repository_ships_each_network_with_its_card(name):
    assert name in available_pretrained()
    card = pretrained_sidecar(name)
    path = pretrained(name)  # the sha256 matches
    assert path.parent == PRETRAINED_DIR
    for field in ("train_command", "data_command", "config", "held_out", "git_commit"):
        assert card[field], field
    family = name.split("_")[0]  # sim or real: the recipe folder
    assert card["train_command"].startswith(f"python train.py experiment={family}/")
    assert card["held_out"]["images"] >= (200 if family == "sim" else 150)
    assert path.stat().st_size < 10e6


def test_every_shipped_network_states_its_scale_and_the_real_ones_their_sensors():
    from pegg.scale import SCALE_KEY, TrainingScale
    from pegg.world.sensor import SENSORS

    for name in available_pretrained():
        card = pretrained_sidecar(name)
        scale = TrainingScale.from_json(card[SCALE_KEY], name)
        assert 0.0005 < scale.m_per_px < 0.01, name  # metres per input pixel: 0.5-10 mm
        if name.startswith("real_"):
            assert card["sensors"] and set(card["sensors"]) <= set(SENSORS), name
            assert card["config"]["module"]["init_from"] == f"pretrained:sim{name[4:]}"
            assert card["config"]["data"]["zoom"][1] > 1.0  # scale augmentation: zooms out
