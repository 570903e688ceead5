"""Issue 21, items 4-6, 8, 10-12: damaged image files, impossible and unknown configuration
values, bomb-like released weights, implausible depth scales and same-size source edits each
end in one ``pegg:`` line naming the file or key (exit status 2), before any work."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from datasets_fixtures import make_cornell, make_jacquard
from test_cli_errors import run_cli
from training_fixtures import REPO

from pegg.cli.common import check_command_line
from pegg.data.cornell import CornellDataset
from pegg.data.datamodules import JacquardDataModule
from pegg.data.prepared import (
    HASHED_ALWAYS_BYTES,
    PreparedSettings,
    check_prepared,
    prepare_dataset,
)
from pegg.errors import DataError
from pegg.inference.errors import InputError
from pegg.inference.files.images import read_depth_metres
from pegg.models.released import ReleasedWeightsError, read_torch_tensors
from pegg.training.config_checks import check_eval_values, check_train_values

CONFIG = "pegg: configuration error: "


@pytest.fixture
def one_line(monkeypatch):
    """Errors as the user sees them: one line, not the traceback the test suite asks for."""
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)


def refusal(capsys, config_name, checks, *overrides) -> str:
    """The one stderr line of :func:`check_command_line` refusing ``overrides`` (exit 2)."""
    with pytest.raises(SystemExit) as caught:
        check_command_line(config_name, checks, ["prog", *overrides])
    assert caught.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize(
    ("override", "line"),
    [
        ("data.batch_size=0", "data.batch_size: 0, expected a whole number >= 1 (samples a batch)"),
        ("data.num_workers=-1", "data.num_workers: -1, expected a whole number >= 0"),
        ("data.train_fraction=1.5", "data.train_fraction: 1.5, expected a fraction between 0"),
        ("module.lr=-1", "module.lr: -1, expected a number > 0 (the learning rate, e.g. 1e-3)"),
        ("module.lr=abc", "module.lr: 'abc', expected a number > 0"),
        ("trainer.max_epochs=-5", "trainer.max_epochs: -5, expected a whole number >= 0, or -1"),
        (
            "data.batchsize=4",
            "data.batchsize=4: no key 'batchsize' in data; closest: data.batch_size "
            "(+data.batchsize=... adds a new key)",
        ),
        (
            "model=pegnet",
            "model=pegnet: no model config 'pegnet', expected one of ggcnn, ggcnn2, grconvnet, "
            "pegg; closest: pegg",
        ),
    ],
)
def test_an_impossible_or_unknown_training_value_is_one_line(capsys, one_line, override, line):
    got = refusal(capsys, "train", check_train_values, "data=jacquard", override)
    assert got.startswith(CONFIG + line), got


def test_a_run_folder_that_is_a_file_is_one_line(capsys, one_line, tmp_path):
    (tmp_path / "file").write_text("not a folder")
    got = refusal(capsys, "train", check_train_values, f"hydra.run.dir={tmp_path / 'file'}")
    assert got == (
        f"{CONFIG}hydra.run.dir: '{tmp_path / 'file'}' is a file, expected a folder (a new one, "
        "or the run's own folder to resume it)"
    )


def test_eval_refuses_an_unknown_split_and_cuda_without_cuda(capsys, one_line):
    got = refusal(capsys, "eval", check_eval_values, "ckpt_path=x.ckpt", "split=train2")
    assert got == f"{CONFIG}split: 'train2', expected test or val"
    if torch.cuda.is_available():
        pytest.skip("CUDA is available here: device=cuda is a valid choice")
    got = refusal(capsys, "eval", check_eval_values, "ckpt_path=x.ckpt", "device=cuda")
    assert got.startswith(f"{CONFIG}device cuda: CUDA is not available here (")
    assert got.endswith("; use device=cpu")  # the one device check: pegg.devices


def test_eval_without_a_checkpoint_is_one_line_naming_the_key(capsys, one_line):
    from pegg.cli.eval import check_eval_command

    got = refusal(capsys, "eval", check_eval_command)
    assert got.startswith(f"{CONFIG}ckpt_path: not given; expected the network to score, e.g. ")
    assert "ckpt_path=pretrained:<name>" in got


def test_valid_overrides_and_sweeps_pass(capsys):
    check_command_line("train", check_train_values, ["p", "data=jacquard", "module.lr=0.01"])
    check_command_line("train", check_train_values, ["p", "-m", "data.batch_size=0,2"])
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(
    ("command", "argv", "line"),
    [
        ("train", ["data.batch_size=0"], "data.batch_size: 0, expected a whole number >= 1"),
        ("eval", ["ckpt_path=x.ckpt", "split=val2"], "split: 'val2', expected test or val"),
        (
            "eval",
            ["ckpt_path=x.ckpt", "backend=tf"],
            "backend: 'tf', expected torch or onnxruntime or openvino",
        ),
        (
            "eval",
            ["ckpt_path=x.ckpt", "precision=fp16"],
            "precision: 'fp16', expected auto or fp32 or",
        ),
        (
            "eval",
            ["ckpt_path=x.ckpt", "threads=-2"],
            "threads: -2, expected null or a whole number >= 1 (CPU threads of onnxruntime",
        ),
        (
            "eval",
            ["ckpt_path=x.ckpt", "num_pictures=-1"],
            "num_pictures: -1, expected a whole number >= 0 (pictures of predicted grasps)",
        ),
        ("prepare", ["verify=maybe"], "verify: 'maybe', expected true or false"),
    ],
)
def test_the_commands_check_their_command_line_before_hydra_runs(
    capsys, one_line, monkeypatch, command, argv, line
):
    import importlib

    monkeypatch.setattr(sys, "argv", [command, *argv])
    with pytest.raises(SystemExit) as caught:
        importlib.import_module(f"pegg.cli.{command}").main()
    assert caught.value.code == 2
    assert capsys.readouterr().err.splitlines()[0].startswith(CONFIG + line)


def test_a_missing_config_folder_is_one_line(capsys, one_line, monkeypatch):
    monkeypatch.setenv("PEGG_CONFIG_DIR", "/nonexistent")
    monkeypatch.setattr("pegg.cli.common.CONFIG_DIR", "/nonexistent")
    assert refusal(capsys, "train", check_train_values) == (
        f"{CONFIG}PEGG_CONFIG_DIR: '/nonexistent', expected a folder holding train.yaml and the "
        "config groups (unset PEGG_CONFIG_DIR to use the shipped configs)"
    )


# --- damaged image files (item 4) -------------------------------------------------------------


def _damage(path: Path, how: str) -> None:
    path.write_bytes(b"" if how == "empty" else path.read_bytes()[: path.stat().st_size // 2])


def _jacquard_module(root: Path, workers: int) -> JacquardDataModule:
    module = JacquardDataModule(
        root,
        input_size=32,
        modality="rgbd",
        batch_size=2,
        num_workers=workers,
        augment=False,
        prepared=False,
    )
    module.setup("fit")
    return module


@pytest.mark.parametrize(
    ("workers", "kind", "how"),
    [
        (0, "RGB.png", "empty"),
        (0, "RGB.png", "truncated"),
        (0, "perfect_depth.tiff", "empty"),
        (0, "perfect_depth.tiff", "truncated"),
        (1, "perfect_depth.tiff", "truncated"),
    ],
)
def test_a_damaged_jacquard_image_is_one_data_error_line_with_any_number_of_workers(
    tmp_path, capfd, workers, kind, how
):
    make_jacquard(tmp_path, count=6, size=48)
    module = _jacquard_module(tmp_path, workers)
    for sample in module.train_dataset.samples:  # every training sample's file
        _damage(Path(str(sample.label_path).replace("grasps.txt", kind)), how)
    capfd.readouterr()
    with pytest.raises(DataError) as caught:
        next(iter(module.train_dataloader()))
    line = caught.value.report()
    assert line.startswith("pegg: data error: ") and "\n" not in line
    path, _, problem = line.removeprefix("pegg: data error: ").partition(": ")
    assert path.endswith(kind) and Path(path).is_file()
    state = "the file is empty (0 bytes)" if how == "empty" else "the file is corrupt, truncated"
    assert problem.startswith(state)
    assert "TIFF" not in capfd.readouterr().err  # no decoder log lines before it


@pytest.mark.parametrize("name", ["pcd0100r.png", "pcd0100d.tiff"])
def test_a_damaged_cornell_image_names_the_file(tmp_path, name):
    make_cornell(tmp_path, count=2)
    dataset = CornellDataset(tmp_path, input_size=32, modality="rgbd")
    dataset.load_depth(0)  # derives pcd0100d.tiff beside the point cloud
    path = tmp_path / "01" / name
    _damage(path, "truncated")
    with pytest.raises(DataError) as caught:
        dataset[0]
    assert caught.value.report().startswith(
        f"pegg: data error: {path}: the file is corrupt, truncated or not an image ("
    )


def test_preparing_a_truncated_image_names_it(tmp_path):
    make_jacquard(tmp_path / "data", count=4, size=32)
    image = sorted((tmp_path / "data").rglob("*_RGB.png"))[1]
    _damage(image, "truncated")
    settings = PreparedSettings("jacquard", 32, "rgbd", "perfect")
    with pytest.raises(DataError, match=f"^{image}: the file is corrupt, truncated or not an"):
        prepare_dataset(settings, tmp_path / "data", tmp_path / "prep", progress=False)
    assert not (tmp_path / "prep").exists()


@pytest.mark.slow
def test_pegg_prepare_reports_a_truncated_image_in_a_worker_as_one_line(tmp_path):
    make_jacquard(tmp_path / "data", count=6, size=48)
    image = next((tmp_path / "data").rglob("*_RGB.png"))
    image.write_bytes(image.read_bytes()[:100])
    args = [
        "-m",
        "pegg.cli.prepare",
        "data=jacquard",
        f"data.root={tmp_path / 'data'}",
        "data.input_size=32",
        "data.num_workers=2",
        f"hydra.run.dir={tmp_path / 'run'}",
    ]
    status, lines = run_cli(args, tmp_path)
    lines = [line for line in lines if not line.startswith("preparing")]  # the progress bar
    assert status == 2 and lines == [
        f"pegg: data error: {image}: the file is corrupt, truncated or not an image (100 "
        "bytes); expected a colour image (PNG)"
    ]


@pytest.mark.slow
def test_train_py_reports_a_damaged_image_in_a_worker_as_one_line(tmp_path):
    make_jacquard(tmp_path / "data", count=6, size=48)
    for image in (tmp_path / "data").rglob("*_RGB.png"):
        image.write_bytes(b"")
    args = [
        str(REPO / "train.py"),
        "data=jacquard",
        f"data.root={tmp_path / 'data'}",
        "data.input_size=32",
        "data.num_workers=1",
        "logger=none",
        "test=false",
        f"hydra.run.dir={tmp_path / 'run'}",
    ]
    status, lines = run_cli(args, tmp_path)
    assert status == 2 and lines[-1].startswith("pegg: data error: ")
    assert "not a PNG file" in lines[-1] and not any("Traceback" in line for line in lines)


# --- released weights (item 10) ---------------------------------------------------------------


def test_a_tiny_file_declaring_a_huge_stride_0_tensor_is_refused_before_it_is_built(tmp_path):
    path = tmp_path / "bomb.pt"
    torch.save({"w": torch.zeros(1).expand(30000, 30000)}, path)
    assert path.stat().st_size < 2000
    start = time.perf_counter()
    with pytest.raises(ReleasedWeightsError) as caught:
        read_torch_tensors(path)
    assert time.perf_counter() - start < 1.0
    assert str(caught.value) == (
        f"{path}: not a readable torch file (w: shape (30000, 30000) (900000000 elements) from "
        "a storage of 1)"
    )


def test_tensor_names_that_are_not_identifiers_are_refused(tmp_path):
    path = tmp_path / "names.pt"
    torch.save({"w\nx": torch.zeros(2)}, path)
    with pytest.raises(ReleasedWeightsError, match=r"a tensor named 'w\\nx'"):
        read_torch_tensors(path)


# --- depth scale (item 11) --------------------------------------------------------------------


def test_16_bit_depth_with_scale_1_is_refused_like_float_depth_in_millimetres(tmp_path):
    path = tmp_path / "a_depth.png"
    cv2.imwrite(str(path), np.full((20, 30), 444, dtype=np.uint16))
    with pytest.raises(InputError) as caught:
        read_depth_metres(path, depth_scale=1.0)
    assert str(caught.value) == (
        f"{path}: median depth 444 with --depth-scale 1 is not plausible in metres (more than "
        "20); give --depth-scale in metres per unit (0.001 for millimetres)"
    )
    assert float(np.median(read_depth_metres(path, depth_scale=0.001))) == pytest.approx(0.444)


# --- prepared datasets' content check (item 12) -----------------------------------------------


def test_a_same_size_edit_with_its_time_reset_is_found_only_by_verify(tmp_path):
    """An image (larger than HASHED_ALWAYS_BYTES: 160 x 160 float32 is 100 KB) is compared by
    size and time unless verify; small files are hashed every time (test_prepared.py)."""
    make_jacquard(tmp_path / "data", count=4, size=160)
    settings = PreparedSettings("jacquard", 32, "d", "perfect")
    location = prepare_dataset(settings, tmp_path / "data", tmp_path / "prep", progress=False)
    depth = sorted((tmp_path / "data").rglob("*_perfect_depth.tiff"))[0]
    before = depth.stat()
    assert before.st_size > HASHED_ALWAYS_BYTES
    image = cv2.imread(str(depth), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(depth), image + np.float32(0.25))
    assert depth.stat().st_size == before.st_size
    os.utime(depth, ns=(before.st_atime_ns, before.st_mtime_ns))
    assert check_prepared(location, settings, tmp_path / "data") == []
    name = depth.relative_to(tmp_path / "data").as_posix()
    assert check_prepared(location, settings, tmp_path / "data", verify=True) == [
        f"source file {name} changed (its content, at the same size and modification time)"
    ]
    module = JacquardDataModule(
        tmp_path / "data",
        input_size=32,
        modality="d",
        prepared=True,
        prepared_dir=tmp_path / "prep2",
        prepared_verify=True,
    )
    module.prepare_data()
    assert module.prepared_differences() == []
