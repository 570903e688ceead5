"""Specification of the INT8 quantisation's settings: which convolutions stay fp32, what is
refused, and that the quantised graph still computes the network's maps."""

import numpy as np
import pytest
import torch

from pegg.inference.export.folding import deploy_copy
from pegg.inference.export.quantise import (
    DEFAULT_SETTINGS,
    FLOAT_LAYERS,
    QuantisationSettings,
    float_convolutions,
    quantise_openvino,
    synthetic_frames,
)
from pegg.models import build_model

SIDE = 32
KEPT = ("stem", "dec4", "heads")


@pytest.fixture(scope="module")
def quantised():
    """A random 1-channel PEGG-Net at 32 px, quantised on 4 random inputs with the stem, the
    last decoder block and the heads kept fp32 (a few seconds)."""
    pytest.importorskip("nncf")
    from pegg.inference.runtimes import openvino_model

    torch.manual_seed(0)
    net = build_model("pegg", in_channels=1).eval()
    graph = openvino_model(deploy_copy(net), SIDE)
    rng = np.random.default_rng(0)
    inputs = [rng.uniform(-1, 1, (1, 1, SIDE, SIDE)).astype(np.float32) for _ in range(4)]
    settings = QuantisationSettings(float_layers=KEPT)
    return net, graph, quantise_openvino(graph.clone(), inputs, settings), inputs


def float_weighted(model) -> set[str]:
    """Convolutions whose weights are a plain fp32 constant (int8 ones are dequantised)."""
    return {
        op.get_friendly_name()
        for op in model.get_ops()
        if op.get_type_name() == "Convolution"
        and op.input_value(1).get_node().get_type_name() == "Constant"
    }


def test_settings_refuse_an_unknown_preset_and_an_unknown_range_rule():
    with pytest.raises(ValueError, match="preset 'fast': expected one of mixed, performance"):
        QuantisationSettings(preset="fast")
    with pytest.raises(ValueError, match="ranges 'max': expected one of minmax, nncf"):
        QuantisationSettings(ranges="max")


def test_the_default_keeps_stem_last_decoder_blocks_and_heads_in_fp32_with_minmax_ranges():
    assert DEFAULT_SETTINGS.float_layers == FLOAT_LAYERS
    assert DEFAULT_SETTINGS.describe() == {
        "float_layers": ["stem", "dec2", "dec3", "dec4", "heads"],
        "preset": "mixed",
        "ranges": "minmax",
        "fast_bias_correction": True,
        "overflow_fix": True,
    }


@pytest.mark.runtimes
def test_float_convolutions_are_found_by_module_name(quantised):
    _, graph, _, _ = quantised
    names = float_convolutions(graph, KEPT)
    assert len(names) == 3  # one convolution each: stem, dec4, the fused heads
    assert all(any(f"__module.{m}." in n for n in names) for m in KEPT)
    assert float_convolutions(graph, ()) == []


@pytest.mark.runtimes
def test_only_the_float_layers_keep_fp32_weights(quantised):
    _, graph, model, _ = quantised
    assert float_weighted(graph) == {
        op.get_friendly_name() for op in graph.get_ops() if op.get_type_name() == "Convolution"
    }
    assert float_weighted(model) == set(float_convolutions(graph, KEPT))
    assert sum(op.get_type_name() == "FakeQuantize" for op in model.get_ops()) >= 12


@pytest.mark.runtimes
def test_the_int8_graph_computes_the_maps_of_the_network_within_a_few_hundredths(quantised):
    from pegg.inference.runtimes import OpenVINORuntime

    net, _, model, inputs = quantised
    x = torch.from_numpy(inputs[0])
    with torch.no_grad():
        want = net(x)
    got = OpenVINORuntime(model, "int8")(x)
    errors = [float((a - b).abs().max()) for a, b in zip(want, got, strict=True)]
    scale = max(float(a.abs().max()) for a in want)
    assert 0 < max(errors) < 0.1 * scale  # quantised (not identical), yet close


def test_int8_float_layers_without_int8_is_refused_in_one_line(tmp_path, capsys, monkeypatch):
    from pegg.cli.export import main as export_main

    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    argv = ["any.ckpt", "--format", "openvino", "--int8-float-layers", "stem"]
    with pytest.raises(SystemExit) as exit_info:
        export_main([*argv, "--out", str(tmp_path / "o")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        "pegg: input error: --int8-float-layers with --precision fp32: it sets an int8 "
        "export's fp32 layers (give --precision int8)"
    )
    assert not (tmp_path / "o").exists()


@pytest.mark.runtimes
def test_a_float_layer_that_holds_no_convolution_is_named_with_the_modules_that_do(quantised):
    from pegg.inference import InputError

    _, graph, _, _ = quantised
    with pytest.raises(
        InputError,
        match=r"int8 float layers dec9: no convolution .*; expected "
        r"modules of dec1, dec2, dec3, dec4, enc1, enc2, enc3, heads, neck, stem$",
    ):
        float_convolutions(graph, ("stem", "dec9"))


@pytest.mark.runtimes
def test_a_tiny_int8_export_records_its_settings_and_runs_in_int8(tmp_path):
    pytest.importorskip("nncf")
    from pegg.inference import GraspPredictor, export_model, read_metadata

    torch.manual_seed(0)
    net = build_model("pegg", in_channels=1).eval()
    settings = QuantisationSettings(float_layers=("stem", "heads"))
    export_model(
        net,
        tmp_path,
        "openvino",
        "int8",
        input_size=SIDE,
        modality="d",
        calibration_frames=2,
        quantisation=settings,
    )
    meta = read_metadata(tmp_path)
    assert meta["calibration"]["frames"] == 2
    assert meta["calibration"]["settings"]["float_layers"] == ["stem", "heads"]
    predictor = GraspPredictor(tmp_path)
    assert predictor.precision == "int8"
    ((rgb, depth),) = synthetic_frames(SIDE, None, 1, seed=7)  # not a calibration scene
    x, _ = predictor.prepare(rgb, depth)
    with torch.no_grad():
        want = net(x)
    errors = [float((a - b).abs().max()) for a, b in zip(want, predictor.maps(x), strict=True)]
    assert 0 < max(errors) < 0.1 * max(float(a.abs().max()) for a in want)
