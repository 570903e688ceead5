"""A corrupt, truncated or foreign checkpoint is one line naming the file and what was expected,
in the loader every consumer uses and in train.py, eval.py and the simulator (exit status 2)."""

import os
import subprocess
import sys

import pytest
import torch
from datasets_fixtures import make_jacquard
from training_fixtures import REPO, compose_cfg, tiny

from pegg.errors import CheckpointError, ConfigError
from pegg.training.checkpoint import check_resumable, load_module
from pegg.training.module import GraspModule
from pegg.training.run import fit

EXPECTED = "expected a GraspModule checkpoint written by pegg training"


@pytest.fixture(scope="module")
def jacquard_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("jacquard")
    make_jacquard(root, count=10, size=96)
    return root


@pytest.fixture(scope="module")
def trained(jacquard_root, tmp_path_factory):
    """A real checkpoint of GG-CNN (rgbd, 64 px)."""
    out = tmp_path_factory.mktemp("trained")
    result = fit(compose_cfg("train", tiny(jacquard_root, out, "model=ggcnn", "test=false")))
    return result["last_checkpoint"]


def bad_files(folder, real):
    """Each kind of bad checkpoint, by name."""
    folder.mkdir(exist_ok=True)
    files = {name: folder / f"{name}.ckpt" for name in ("random", "truncated", "plain", "other")}
    files["random"].write_bytes(os.urandom(4096))
    data = open(real, "rb").read()
    files["truncated"].write_bytes(data[: len(data) // 2])
    torch.save({"a": 1}, files["plain"])
    torch.save(
        {"state_dict": {"w": torch.zeros(2)}, "hyper_parameters": {"lr": 0.1}}, files["other"]
    )
    return files


@pytest.mark.parametrize(
    "kind, reason",
    [
        ("random", "is not a readable checkpoint"),
        ("truncated", "is not a readable checkpoint"),
        ("plain", "not a Lightning checkpoint"),
        ("other", "a checkpoint of another model .*lack model, modality, input_size"),
    ],
)
def test_a_bad_file_is_one_checkpoint_error_naming_it(kind, reason, trained, tmp_path):
    path = bad_files(tmp_path, trained)[kind]
    with pytest.raises(CheckpointError, match=reason) as caught:
        load_module(path)
    line = caught.value.report()
    assert str(path) in line and EXPECTED in line and "\n" not in line
    assert "weights_only" not in line


def test_weights_of_another_network_are_refused_naming_the_model(trained, tmp_path):
    state = torch.load(trained, map_location="cpu", weights_only=True)
    state["hyper_parameters"]["model"] = {"name": "ggcnn2"}
    path = tmp_path / "mixed.ckpt"
    torch.save(state, path)
    with pytest.raises(CheckpointError, match=r"its weights do not fit model 'ggcnn2'"):
        load_module(path)


def test_a_real_checkpoint_loads_and_a_weights_only_one_cannot_resume(trained, tmp_path):
    module = load_module(trained)
    assert module.hparams.model["name"] == "ggcnn" and module.hparams.input_size == 64
    state = torch.load(trained, map_location="cpu", weights_only=True)
    weights_only = {k: state[k] for k in ("state_dict", "hyper_parameters")}
    path = tmp_path / "weights.ckpt"
    torch.save(weights_only, path)
    with pytest.raises(CheckpointError, match=r"holds no training state .* cannot resume"):
        check_resumable(path, GraspModule(**state["hyper_parameters"]))


def one_line_run(args, cwd):
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    proc = subprocess.run(
        [sys.executable, "-W", "ignore", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env={**env, "OMP_NUM_THREADS": "1"},
        timeout=300,
    )
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    return proc.returncode, lines


def test_train_eval_and_the_simulator_report_a_corrupt_checkpoint_in_one_line(
    trained, jacquard_root, tmp_path
):
    path = bad_files(tmp_path / "bad", trained)["random"]
    data = ["data=jacquard", f"data.root={jacquard_root}", "data.num_workers=0"]
    runs = {
        "train": [str(REPO / "train.py"), *data, "logger=none", f"ckpt_path={path}"],
        "eval": [str(REPO / "eval.py"), *data, f"ckpt_path={path}"],
        "sim": ["-m", "pegg.sim", "--trials", "1", "--ckpt", str(path), "--out", "sim"],
    }
    keys = {"train": "ckpt_path", "eval": "ckpt_path", "sim": "--ckpt"}
    for name, args in runs.items():
        if name != "sim":
            args.append(f"hydra.run.dir={tmp_path / name}")
        status, lines = one_line_run(args, tmp_path)
        lines = [line for line in lines if not line.startswith("pybullet build time")]
        assert status == 2, (name, lines)
        assert lines == [
            f"pegg: checkpoint error: {keys[name]}='{path}' is not a readable checkpoint "
            "(corrupt, truncated, or holding objects other than tensors and plain values); "
            f"{EXPECTED} (checkpoints/*.ckpt)"
        ], name


def test_init_from_starts_a_fresh_run_from_a_checkpoints_weights(trained, jacquard_root, tmp_path):
    run = tiny(jacquard_root, tmp_path / "run", "model=ggcnn", "test=false", "module.lr=1e-12")
    result = fit(compose_cfg("train", [*run, f"+module.init_from={trained}"]))
    start = torch.load(trained, weights_only=True)["state_dict"]
    end = torch.load(result["last_checkpoint"], weights_only=True)
    assert (end["epoch"], end["global_step"]) == (0, 2)  # trained afresh, not resumed
    weights = [k for k in start if "running_" not in k and "num_batches" not in k]
    assert all(torch.allclose(end["state_dict"][k], start[k], atol=1e-6) for k in weights)
    other = tiny(jacquard_root, tmp_path / "other", "model=ggcnn", "modality=d")
    with pytest.raises(ConfigError, match=r"data.modality='d' but the checkpoint .* 'rgbd'"):
        fit(compose_cfg("train", [*other, f"+module.init_from={trained}"]))
