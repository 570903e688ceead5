"""Specification of ``GraspPredictor``: training's input pipeline, post-processing and detection
on every backend."""

import numpy as np
import pytest
import torch
from test_export import SIZE, max_error, randomise_batchnorm, write_checkpoint

from pegg.data.dataset import resize_square
from pegg.data.normalise import make_input
from pegg.detection import detect_grasps
from pegg.encoding import postprocess
from pegg.errors import ConfigError
from pegg.inference import PREDICTION_STAGES, GraspPredictor, InputError, export_model
from pegg.models import build_model

pytestmark = pytest.mark.runtimes  # OpenVINO / ONNX Runtime: a pytest process of their own


def frame(height=60, width=80, seed=0):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    depth = rng.uniform(0.4, 0.6, (height, width)).astype(np.float32)
    return rgb, depth


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(0)
    return randomise_batchnorm(build_model("pegg", in_channels=4))


def test_input_is_the_centred_square_resized_and_normalised_as_in_training(net):
    rgb, depth = frame(60, 80)
    x, crop = GraspPredictor(net, input_size=SIZE).prepare(rgb, depth)
    assert (crop.top, crop.left, crop.side, crop.size) == (0, 10, 60, SIZE)
    want = make_input(
        resize_square(depth[:, 10:70].copy(), SIZE),
        resize_square(rgb[:, 10:70].copy(), SIZE),
        "rgbd",
    )
    assert x.shape == (1, 4, SIZE, SIZE) and torch.equal(x[0], torch.from_numpy(want))


def test_grasps_are_the_training_detections_mapped_back_to_the_frame(net):
    rgb, depth = frame(48, 40)
    predictor = GraspPredictor(net, input_size=SIZE, k=3, min_distance=4, threshold=None)
    result = predictor.predict(rgb, depth)
    x, crop = predictor.prepare(rgb, depth)
    with torch.no_grad():
        (want,) = detect_grasps(*postprocess(*net(x)), k=3, min_distance=4, threshold=None)
    assert len(want) > 0 and torch.equal(result.input_grasps.centres, want.centres)
    # the frame's 40 x 40 centred square (rows 4..43) shown at 32 px: pixels scale by 40 / 32
    np.testing.assert_allclose(
        result.grasps.centres, want.centres.numpy() * 40 / 32 + [4, 0], atol=1e-4
    )
    np.testing.assert_allclose(result.grasps.openings, want.openings.numpy() * 40 / 32, rtol=1e-5)
    np.testing.assert_allclose(result.grasps.quality, want.quality.numpy())
    assert set(result.timings) == set(PREDICTION_STAGES)
    assert result.quality.shape == result.angle.shape == result.opening_px.shape == (SIZE, SIZE)


OPTIONS = dict(input_size=SIZE, k=2, min_distance=4, threshold=None)
RUNS = [("torch", "fp32"), ("onnxruntime", "fp32"), ("openvino", "fp32"), ("openvino", "bf16")]


@pytest.fixture(scope="module")
def predictors(net):
    """The module on each backend and precision (converted in memory)."""
    runs = [*RUNS, ("torch", "bf16")]
    return {run: GraspPredictor(net, backend=run[0], precision=run[1], **OPTIONS) for run in runs}


@pytest.mark.parametrize(
    ("run", "tolerance"),
    [
        (("onnxruntime", "fp32"), 1e-4),
        (("openvino", "fp32"), 1e-4),
        (("openvino", "bf16"), 0.05),
        (("torch", "bf16"), 0.05),
    ],
)
def test_every_backend_computes_the_eager_maps_of_a_module(predictors, run, tolerance):
    rgb, depth = frame()
    reference, other = predictors["torch", "fp32"], predictors[run]
    x, _ = reference.prepare(rgb, depth)
    assert max_error(other.maps(x), reference.maps(x)) < tolerance
    assert (other.backend, other.precision) == run


def test_fp32_backends_detect_the_same_grasps(predictors):
    rgb, depth = frame(seed=3)
    results = [predictors[run].predict(rgb, depth).grasps for run in RUNS if run[1] == "fp32"]
    assert len(results[0]) >= 1
    for other in results[1:]:
        np.testing.assert_array_equal(other.centres, results[0].centres)
        np.testing.assert_allclose(other.angles, results[0].angles, atol=1e-4)


def test_a_checkpoint_brings_its_modality_and_input_size(tmp_path):
    module = write_checkpoint(tmp_path / "d.ckpt", name="ggcnn2", modality="d", size=24)
    predictor = GraspPredictor(tmp_path / "d.ckpt")
    assert (predictor.model, predictor.modality, predictor.input_size) == ("ggcnn2", "d", 24)
    _, depth = frame()
    x, _ = predictor.prepare(None, depth)
    with torch.no_grad():
        assert max_error(predictor.maps(x), module.net.eval()(x)) == 0.0
    assert GraspPredictor(module, input_size=40).input_size == 40
    with pytest.raises(InputError, match="takes modality 'd' \\(1 channels\\), not 'rgbd'"):
        GraspPredictor(tmp_path / "d.ckpt", modality="rgbd")


def test_frames_that_do_not_fit_are_refused_with_a_reason(net):
    predictor = GraspPredictor(net, input_size=SIZE)
    rgb, depth = frame(60, 80)
    with pytest.raises(InputError, match=r"depth: depth is 80x50 but the colour image is 80x60"):
        predictor.predict(rgb, depth[:50])
    with pytest.raises(InputError, match="modality 'rgbd' needs depth="):
        predictor.predict(rgb, None)
    with pytest.raises(InputError, match="give input_size="):
        GraspPredictor(net)
    with pytest.raises(InputError, match="expected a checkpoint path, a GraspModule"):
        GraspPredictor(42)
    with pytest.raises(ConfigError, match="checkpoint='missing.ckpt' is not a checkpoint file"):
        GraspPredictor("missing.ckpt")


def test_an_export_runs_on_its_own_backend_only(net, tmp_path):
    result = export_model(net, tmp_path / "o", "openvino", input_size=SIZE)
    with pytest.raises(InputError, match="not 'torch' \\(give the checkpoint for torch\\)"):
        GraspPredictor(result.path, backend="torch")
    with pytest.raises(InputError, match="onnxruntime reads .onnx files"):
        GraspPredictor(result.path, backend="onnxruntime")
