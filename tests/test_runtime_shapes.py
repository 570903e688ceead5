"""Specification of the runtimes' free input sides (one compiled model per frame size, kept)
and of the INT8 export: written, loaded, and agreeing with fp32 on the best grasp."""

import warnings

import numpy as np
import pytest
import torch

from pegg.inference import GraspPredictor, InputError, export_model, read_metadata, runtimes
from pegg.inference.export.folding import deploy_copy
from pegg.inference.export.quantise import DEFAULT_SETTINGS, synthetic_frames
from pegg.inference.predictor import ScaleWarning
from pegg.models import build_model

pytestmark = pytest.mark.runtimes  # OpenVINO / ONNX Runtime: a pytest process of their own


def pegg_net(channels=1):
    torch.manual_seed(0)
    return build_model("pegg", in_channels=channels).eval()


def max_error(a, b):
    return max(float((x - y).abs().max()) for x, y in zip(a, b, strict=True))


def test_converted_graphs_take_any_multiple_of_the_stride_and_compute_the_eager_maps():
    net = pegg_net()
    folded = deploy_copy(net)
    ov = runtimes.OpenVINORuntime(runtimes.openvino_model(folded, 32), "fp32", multiple=8)
    ort = runtimes.OnnxRuntime(
        runtimes.onnx_model(folded, 32).SerializeToString(), "fp32", multiple=8
    )
    assert ort.fixed_size is None and ov.fixed_size is None
    for shape in [(1, 1, 40, 56), (2, 1, 24, 16)]:
        x = torch.from_numpy(np.random.default_rng(0).uniform(-1, 1, shape)).float()
        with torch.no_grad():
            want = net(x)
        assert max_error(ov(x), want) < 1e-4
        assert max_error(ort(x), want) < 1e-4
    with pytest.raises(InputError, match=r"input \(1, 1, 36, 40\), expected \(B, 1, H, W\), "):
        ov(np.zeros((1, 1, 36, 40), dtype=np.float32))


def test_openvino_compiles_once_per_input_shape_and_keeps_the_recent_ones():
    ov = runtimes.OpenVINORuntime(runtimes.openvino_model(deploy_copy(pegg_net()), 32))
    x = np.zeros((1, 1, 32, 48), dtype=np.float32)
    ov(x)
    first = ov.compiled
    ov(x)
    assert ov.compiled is first and len(ov._compiled) == 1  # the same shape: reused
    for side in range(1, runtimes.COMPILED_SHAPES + 1):
        ov(np.zeros((1, 1, 8 * side, 16), dtype=np.float32))
    assert len(ov._compiled) == runtimes.COMPILED_SHAPES
    assert (1, 1, 32, 48) not in ov._compiled  # the least recently used went first


SHIPPED = "pretrained:real_pegg_rgbd"  # trained: its quality maps have real peaks


@pytest.fixture(scope="module")
def int8_export(tmp_path_factory):
    """The shipped network traced at 64 px and quantised on 8 synthetic frames (small and
    quick; the same code path as a full export)."""
    out = tmp_path_factory.mktemp("int8")
    export_model(SHIPPED, out, "openvino", "int8", input_size=64, calibration_frames=8)
    return out


@pytest.mark.slow  # NNCF's quantisation: 10-60 s
def test_an_int8_export_records_its_precision_and_calibration(int8_export):
    meta = read_metadata(int8_export)
    assert meta["precision"] == "int8" and meta["calibration"]["frames"] == 8
    assert meta["calibration"]["settings"] == DEFAULT_SETTINGS.describe()
    assert 0 < meta["max_abs_error_int8"] < 1.0  # measured on a random input, recorded
    assert meta["input_shape"] == ["batch", 4, "height", "width"]


@pytest.mark.slow
def test_an_int8_export_loads_in_int8_and_refuses_another_precision(int8_export):
    assert GraspPredictor(int8_export).precision == "int8"  # auto: the export's int8
    with pytest.raises(InputError, match="exported for int8"):
        GraspPredictor(int8_export, precision="fp32")
    with pytest.raises(InputError, match="runs an int8 export"):
        GraspPredictor(pegg_net(4), precision="int8", input_size=64, modality="rgbd")


@pytest.mark.slow
def test_int8_finds_the_best_grasp_of_fp32_on_synthetic_frames(int8_export):
    # peaks 8 px apart and from the border: a 64 px frame keeps room for them
    int8 = GraspPredictor(int8_export, min_distance=8)
    fp32 = GraspPredictor(
        SHIPPED, backend="openvino", precision="fp32", input_size=64, min_distance=8
    )
    frames = synthetic_frames(64, int8.scale, 6, seed=5)  # not the calibration scenes
    agree = found = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScaleWarning)
        for rgb, depth in frames:
            want, got = (p.predict(rgb, depth, k=1) for p in (fp32, int8))
            maps_error = max_error(want.maps, got.maps)
            assert maps_error < 0.5
            found += len(want.grasps)
            agree += len(want.grasps) == len(got.grasps) and (
                len(want.grasps) == 0
                or np.abs(want.grasps.centres[0] - got.grasps.centres[0]).max() <= 2
            )
    assert found >= 4 and agree >= 5  # of 6
