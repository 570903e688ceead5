"""Specification of BatchNorm folding, ONNX / OpenVINO export and the inference backends."""

import json
import shutil
from pathlib import Path

import lightning
import numpy as np
import pytest
import torch
from torch import nn

from pegg.card import CARD_KEY
from pegg.cli.export import main as export_main
from pegg.cpu import auto_precision
from pegg.inference import (
    BackendUnavailable,
    GraspPredictor,
    InputError,
    export_model,
    fold_batchnorm,
    read_metadata,
    runtimes,
)
from pegg.inference.export import writer as export_module
from pegg.models import available_models, build_model
from pegg.training.module import GraspModule

pytestmark = pytest.mark.runtimes  # OpenVINO / ONNX Runtime: a pytest process of their own

SIZE = 32


def randomise_batchnorm(net: nn.Module, seed: int = 0) -> nn.Module:
    """Give every BatchNorm statistics and affine terms far from the identity."""
    g = torch.Generator().manual_seed(seed)
    for m in net.modules():
        if isinstance(m, nn.BatchNorm2d):
            n = m.num_features
            m.running_mean.copy_(torch.rand(n, generator=g) - 0.5)
            m.running_var.copy_(torch.rand(n, generator=g) * 1.5 + 0.5)
            m.weight.data.copy_(torch.rand(n, generator=g) + 0.5)
            m.bias.data.copy_(torch.rand(n, generator=g) * 0.4 - 0.2)
    return net.eval()


def write_checkpoint(
    path: Path, name: str = "pegg", modality: str = "rgbd", size: int = SIZE, seed: int = 0
):
    """A GraspModule checkpoint as Lightning writes it (state dict, hyper-parameters and the
    network card that ``GraspModule.on_save_checkpoint`` adds)."""
    channels = {"d": 1, "rgb": 3, "rgbd": 4}[modality]
    # seeded weights, whatever ran before in the process: a test of a random network's peaks
    # must see the same network every run
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        module = GraspModule(
            {"name": name, "in_channels": channels}, modality=modality, input_size=size
        )
    randomise_batchnorm(module.net)
    torch.save(
        {
            "state_dict": module.state_dict(),
            "hyper_parameters": dict(module.hparams),
            "pytorch-lightning_version": lightning.__version__,
            CARD_KEY: module.card().to_json(),
        },
        path,
    )
    return module


def random_input(channels: int = 4, size: int = SIZE, batch: int = 2) -> torch.Tensor:
    rng = np.random.default_rng(1)
    return torch.from_numpy(rng.uniform(-1, 1, (batch, channels, size, size)).astype(np.float32))


def max_error(a, b) -> float:
    pairs = zip(a, b, strict=True)
    return max(float((torch.as_tensor(x) - torch.as_tensor(y)).abs().max()) for x, y in pairs)


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    path = tmp_path_factory.mktemp("ckpt") / "tiny.ckpt"
    module = write_checkpoint(path)
    return path, module


@pytest.fixture(scope="module")
def exports(checkpoint, tmp_path_factory):
    """The tiny PEGG-Net checkpoint exported in both formats (fp32)."""
    root = tmp_path_factory.mktemp("exports")
    path, _ = checkpoint
    return {fmt: export_model(path, root / fmt, fmt) for fmt in ("onnx", "openvino")}


# --- BatchNorm folding ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", available_models())
def test_folded_network_equals_the_original_and_has_no_batchnorm(name):
    net = randomise_batchnorm(build_model(name, in_channels=4))
    folded = fold_batchnorm(net)
    x = random_input()
    with torch.no_grad():
        assert max_error(folded(x), net(x)) < 1e-5
    assert not any(isinstance(m, nn.BatchNorm2d) for m in folded.modules())
    assert any(isinstance(m, nn.BatchNorm2d) for m in net.modules()) == (
        name in ("pegg", "grconvnet")
    )


def test_folding_leaves_the_original_network_untouched():
    net = randomise_batchnorm(build_model("pegg", in_channels=1))
    before = {k: v.clone() for k, v in net.state_dict().items()}
    fold_batchnorm(net)
    assert all(torch.equal(before[k], v) for k, v in net.state_dict().items())


def test_openvino_finds_each_map_when_the_static_shape_merges_output_names():
    # GG-CNN's output crop folds away at 96 px, giving each output port several tensor names
    # (as a model exported before the heads were fused has)
    net = build_model("ggcnn", in_channels=4).eval()
    runtime = runtimes.OpenVINORuntime(runtimes.openvino_model(fold_batchnorm(net), 96), "fp32")
    x = random_input(size=96, batch=1)
    with torch.no_grad():
        assert max_error(runtime(x), net(x)) < 1e-5
    assert all(len(port.get_names()) > 1 for port in runtime.compiled.outputs)


def test_a_batchnorm_without_a_convolution_before_it_is_refused():
    net = nn.Sequential(nn.ReLU(), nn.BatchNorm2d(3))
    with pytest.raises(ValueError, match="do not follow a convolution"):
        fold_batchnorm(net)


# --- export --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("fmt", "backend", "precision", "tolerance"),
    [
        ("onnx", "onnxruntime", "fp32", 1e-4),
        ("onnx", "openvino", "fp32", 1e-4),
        ("openvino", "openvino", "fp32", 1e-4),
        ("openvino", "openvino", "bf16", 0.05),
    ],
)
def test_exported_model_computes_the_eager_maps(
    exports, checkpoint, fmt, backend, precision, tolerance
):
    _, module = checkpoint
    predictor = GraspPredictor(exports[fmt].path, backend=backend, precision=precision)
    x = random_input(batch=3)
    with torch.no_grad():
        want = module.net.eval()(x)
    got = predictor.maps(x)
    assert [tuple(m.shape) for m in got] == [(3, 1, SIZE, SIZE)] * 4
    assert max_error(got, want) < tolerance


def test_metadata_travels_in_the_file_and_beside_it(exports, checkpoint):
    path, _ = checkpoint
    for fmt, result in exports.items():
        meta = read_metadata(result.path)
        assert meta == result.metadata
        assert json.loads(result.path.with_suffix(".json").read_text()) == meta
        assert meta["model"] == "pegg" and meta["options"] == {}
        assert meta["modality"] == "rgbd" and meta["in_channels"] == 4
        assert meta["input_size"] == SIZE and meta["channel_order"] == [
            "depth",
            "red",
            "green",
            "blue",
        ]
        assert meta["outputs"][:3] == ["quality", "cos", "sin"]
        assert meta["opening_scale"] == 150.0 and meta["batchnorm_folded"] is True
        assert meta["export_format"] == fmt and meta["precision"] == "fp32"
        assert meta["source"] == str(path) and len(meta["source_sha256"]) == 64
        assert meta["max_abs_error_fp32"] < 1e-4
        assert "pegg.data.normalise.make_input" == meta["normalisation"]["function"]
        assert meta["pegg_card"]["pegg_scale"] is None  # its checkpoint records no training scale


def test_the_training_scale_travels_from_checkpoint_to_export_to_predictor(tmp_path):
    from pegg.scale import SCALE_KEY, TrainingScale
    from pegg.training.checkpoint import save_checkpoint

    module = write_checkpoint(tmp_path / "unused.ckpt")
    module.training_scale = TrainingScale(0.0023, 0.0014, 0.0032, "synthetic jacquard set")
    path = save_checkpoint(module, tmp_path / "scaled.ckpt")
    result = export_model(path, tmp_path / "out", "onnx")
    assert read_metadata(result.path)["pegg_card"][SCALE_KEY] == module.training_scale.to_json()
    sidecar = json.loads((tmp_path / "out" / "model.json").read_text())
    assert sidecar["pegg_card"][SCALE_KEY]["m_per_px"] == 0.0023
    assert GraspPredictor(result.path).scale == module.training_scale
    assert GraspPredictor(path).scale == module.training_scale
    assert GraspPredictor(result.path, scale=0.001).scale == TrainingScale.given(0.001, "given")


def test_an_exported_file_alone_still_carries_its_metadata(exports, tmp_path):
    lone = tmp_path / "renamed.onnx"
    shutil.copy(exports["onnx"].path, lone)
    assert read_metadata(lone) == exports["onnx"].metadata
    assert GraspPredictor(lone).input_size == SIZE


def test_export_at_another_multiple_of_the_models_input_size(checkpoint, tmp_path):
    path, module = checkpoint
    result = export_model(path, tmp_path / "o", "openvino", input_size=48)
    assert result.metadata["input_size"] == 48
    x = random_input(size=48, batch=1)
    with torch.no_grad():
        assert max_error(GraspPredictor(result.path).maps(x), module.net(x)) < 1e-4


def test_export_refuses_a_size_the_model_cannot_take(checkpoint, tmp_path):
    with pytest.raises(InputError, match="multiples of 8 \\(try 32 or 40\\)"):
        export_model(checkpoint[0], tmp_path / "o", "onnx", input_size=36)
    assert not (tmp_path / "o").exists()


def test_export_refuses_to_overwrite_unless_forced(checkpoint, exports, tmp_path):
    out = tmp_path / "o"
    shutil.copytree(exports["onnx"].path.parent, out)
    before = (out / "model.onnx").read_bytes()
    with pytest.raises(InputError, match="model.onnx, model.json already exist.*--force"):
        export_model(checkpoint[0], out, "onnx")
    assert (out / "model.onnx").read_bytes() == before
    export_model(checkpoint[0], out, "onnx", input_size=16, force=True)
    assert read_metadata(out / "model.onnx")["input_size"] == 16


def test_a_failed_export_writes_nothing(checkpoint, tmp_path, monkeypatch):
    def broken(net, size):
        raise RuntimeError("exporter crashed")

    monkeypatch.setattr(export_module, "onnx_model", broken)
    with pytest.raises(RuntimeError, match="exporter crashed"):
        export_model(checkpoint[0], tmp_path / "o", "onnx")
    assert list(tmp_path.iterdir()) == []


def test_bf16_onnx_export_is_refused_with_the_alternative(checkpoint, tmp_path):
    with pytest.raises(InputError, match="--format openvino --precision bf16"):
        export_model(checkpoint[0], tmp_path / "o", "onnx", "bf16")
    assert list(tmp_path.iterdir()) == []


def test_openvino_bf16_export_records_its_precision(checkpoint, tmp_path):
    result = export_model(checkpoint[0], tmp_path / "o", "openvino", "bf16")
    assert read_metadata(result.path)["precision"] == "bf16"
    predictor = GraspPredictor(tmp_path / "o", precision="bf16")
    assert (predictor.backend, predictor.precision) == ("openvino", "bf16")
    # by default the CPU decides: bf16 only where it computes bf16 natively (pegg.cpu)
    assert GraspPredictor(tmp_path / "o").precision == auto_precision()


@pytest.mark.skipif(
    auto_precision() != "bf16",
    reason="without native bf16 (pegg.cpu) OpenVINO runs a bf16 hint in fp32: no bf16 difference",
)
def test_a_bf16_export_reports_the_bf16_difference_not_the_fp32_one(checkpoint, tmp_path):
    meta = export_model(checkpoint[0], tmp_path / "o", "openvino", "bf16").metadata
    fp32, bf16 = meta["max_abs_error_fp32"], meta["max_abs_error_bf16"]
    assert fp32 < 1e-3 < bf16 < 0.2  # bf16 keeps 8 bits of mantissa: O(1e-2) on O(1) maps
    x = random_input(batch=1)
    want = runtimes.TorchRuntime(checkpoint[1].net)(x)
    in_bf16 = GraspPredictor(tmp_path / "o", precision="bf16")
    running = max_error(in_bf16.maps(x), want)  # another random input
    assert bf16 / 3 < running < 3 * bf16
    fp32_only = export_model(checkpoint[0], tmp_path / "f", "openvino", "fp32").metadata
    assert fp32_only["max_abs_error_bf16"] is None


def test_checkpoint_that_does_not_load_is_one_line_naming_it(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)  # one line, not the traceback
    bad = tmp_path / "broken.ckpt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(SystemExit) as exit_info:
        export_main([str(bad), "--out", str(tmp_path / "o")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith(
        f"pegg: checkpoint error: checkpoint='{bad}' is not a readable checkpoint"
    )
    assert not (tmp_path / "o").exists()


def test_pegg_export_command_writes_the_files(checkpoint, tmp_path, capsys):
    out = tmp_path / "ov"
    argv = [str(checkpoint[0]), "--format", "openvino", "--precision", "bf16", "--out", str(out)]
    assert export_main(argv) == 0
    assert sorted(p.name for p in out.iterdir()) == ["model.bin", "model.json", "model.xml"]
    printed = capsys.readouterr().out
    assert "pegg (rgbd, 32 px, bf16) ->" in printed
    bf16 = json.loads((out / "model.json").read_text())["max_abs_error_bf16"]
    assert f"bf16 run's max. difference from eager fp32 {bf16:.1e}" in printed


def test_a_backend_that_is_not_installed_says_which_extra_to_install(monkeypatch, checkpoint):
    real = runtimes.importlib.import_module

    def without_openvino(name, *args):
        if name == "openvino":
            raise ImportError("No module named 'openvino'")
        return real(name, *args)

    monkeypatch.setattr(runtimes.importlib, "import_module", without_openvino)
    with pytest.raises(BackendUnavailable, match=r"openvino package.*pip install 'pegg\[deploy\]'"):
        GraspPredictor(checkpoint[0], backend="openvino")


def test_unknown_backend_and_precision_are_named():
    net = build_model("ggcnn", in_channels=1)
    with pytest.raises(InputError, match="backend 'tensorrt': expected one of torch, onnxruntime"):
        GraspPredictor(net, backend="tensorrt", input_size=SIZE)
    with pytest.raises(InputError, match="precision 'fp8'"):
        GraspPredictor(net, precision="fp8", input_size=SIZE)


def test_onnxruntime_refuses_bf16_and_points_at_openvino(exports):
    with pytest.raises(InputError, match="backend='openvino'"):
        GraspPredictor(exports["onnx"].path, precision="bf16")


def test_an_exported_model_takes_any_multiple_of_the_stride_and_refuses_other_sides(exports):
    predictor = GraspPredictor(exports["openvino"].path)
    assert predictor.maps(random_input(size=40, batch=1)).quality.shape == (1, 1, 40, 40)
    with pytest.raises(
        InputError, match=r"input \(1, 4, 36, 36\), expected \(B, 4, H, W\), sides multiples of 8"
    ):
        predictor.maps(random_input(size=36, batch=1))
    with pytest.raises(InputError, match="exported for 32 px inputs, not 64"):
        GraspPredictor(exports["openvino"].path, input_size=64)


def test_export_to_another_filesystem_or_a_link_to_one_is_written(
    checkpoint,
    tmp_path,
    tmpfs,
):
    export_model(checkpoint[0], tmpfs, "onnx")  # the mount point itself
    assert (tmpfs / "model.onnx").is_file() and (tmpfs / "model.json").is_file()
    (tmp_path / "link").symlink_to(tmpfs / "target")
    assert export_main([str(checkpoint[0]), "--out", str(tmp_path / "link")]) == 0
    assert (tmpfs / "target" / "model.onnx").is_file()
    assert not list(tmpfs.rglob(".*")) and not list(tmp_path.glob(".*"))
