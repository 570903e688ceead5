"""Specification of `pegg.models`: registry, architectures (docs/protocol.md section 10), blocks,
summary."""

from __future__ import annotations

import functools
import math

import pytest
import torch
import torch.nn.functional as F
from torch import nn

from pegg.models import (
    GraspMaps,
    ModelInputError,
    available_models,
    build_model,
    check_in_channels,
    check_input_size,
    count_flops,
    count_parameters,
    get_model_class,
    make_activation,
    model_summary,
)
from pegg.models.blocks import SPP, fit_to_size

MODELS = available_models()


@functools.cache
def _eval_model(name: str, in_channels: int) -> nn.Module:
    torch.manual_seed(0)
    return build_model(name, in_channels).eval()


def _forward(model: nn.Module, side: int, in_channels: int) -> GraspMaps:
    with torch.no_grad():
        return model(torch.randn(1, in_channels, side, side))


# --- registry ------------------------------------------------------------------------------


def test_available_models_are_the_four_networks():
    assert available_models() == ["ggcnn", "ggcnn2", "grconvnet", "pegg"]


def test_unknown_model_name_lists_the_choices():
    with pytest.raises(ValueError, match="unknown model 'resnet'.*ggcnn, ggcnn2, grconvnet, pegg"):
        build_model("resnet")


def test_unknown_option_is_named_with_the_accepted_ones():
    with pytest.raises(
        ValueError, match="unknown option.*depth.*accepted: activation, downsampling"
    ):
        build_model("pegg", depth=3)


def test_models_expose_in_channels_and_input_multiple():
    assert {n: get_model_class(n).input_multiple for n in MODELS} == {
        "ggcnn": 1,
        "ggcnn2": 1,
        "grconvnet": 1,
        "pegg": 8,
    }
    assert build_model("ggcnn2", in_channels=3).in_channels == 3


def test_input_size_rule_takes_multiples_of_the_model_stride_and_names_the_nearest():
    assert {n: check_input_size(n, 104) for n in MODELS} == dict.fromkeys(MODELS, 104)
    assert check_input_size("ggcnn", 101) == 101
    with pytest.raises(
        ModelInputError,
        match=r"^100 does not suit model 'pegg': input sides must "
        r"be multiples of 8 \(try 96 or 104\)$",
    ):
        check_input_size("pegg", 100)
    with pytest.raises(ModelInputError, match=r"^4 does not suit .* \(try 8 or 8\)$"):
        check_input_size("pegg", 4)
    for bad in (0, -8, 8.0, True, "224"):
        with pytest.raises(ModelInputError, match="must be a positive integer number of pixels"):
            check_input_size("ggcnn", bad)


def test_in_channels_rule_follows_the_modality_and_refuses_a_contradiction():
    assert [check_in_channels(None, m) for m in ("d", "rgb", "rgbd")] == [1, 3, 4]
    assert check_in_channels(3, "rgb") == 3
    with pytest.raises(
        ModelInputError, match=r"^4 contradicts data.modality='d' \(1 input channels\)"
    ):
        check_in_channels(4, "d", modality_key="data.modality")


# --- parameter counts (docs/protocol.md section 10) -----------------------------------------


@pytest.mark.parametrize(
    ("name", "in_channels", "expected"),
    [
        ("pegg", 1, 1_383_460),
        ("pegg", 4, 1_384_324),
        ("ggcnn", 4, 70_196),
        ("ggcnn2", 4, 72_484),
        ("ggcnn2", 1, 66_676),
        ("grconvnet", 4, 1_900_900),
    ],
)
def test_parameter_count_matches_the_protocol(name, in_channels, expected):
    assert count_parameters(build_model(name, in_channels)) == expected


def test_grconvnet_channel_size_scales_the_first_conv():
    model = build_model("grconvnet", 4, channel_size=16)
    assert model.encoder[0][0].out_channels == 16
    assert count_parameters(model) < 1_900_900


# --- output shapes ---------------------------------------------------------------------------


def _assert_maps_shape(maps: GraspMaps, side: int) -> None:
    assert isinstance(maps, GraspMaps)
    assert [tuple(m.shape) for m in maps] == [(1, 1, side, side)] * 4


@pytest.mark.parametrize("in_channels", [1, 3, 4])
@pytest.mark.parametrize(
    ("name", "side"),
    [(n, s) for n in MODELS for s in (64, 96)]
    # GG-CNN's raw output is 9 px too long at 63 and 2 px short at 62; GR-ConvNet's 2 px short at 66
    + [("ggcnn", 63), ("ggcnn", 62), ("ggcnn2", 70), ("grconvnet", 66)],
)
def test_output_maps_have_the_input_size_small(name, side, in_channels):
    _assert_maps_shape(_forward(_eval_model(name, in_channels), side, in_channels), side)


@pytest.mark.parametrize("in_channels", [1, 3, 4])
@pytest.mark.parametrize(
    ("name", "side"),
    [(n, s) for n in MODELS for s in (224, 304, 320)]
    + [("ggcnn", 300)]
    + [pytest.param(n, 480, marks=pytest.mark.slow) for n in MODELS],
)
def test_output_maps_have_the_input_size_at_paper_sizes(name, side, in_channels):
    _assert_maps_shape(_forward(_eval_model(name, in_channels), side, in_channels), side)


def test_pegg_rejects_a_side_that_is_not_a_multiple_of_8():
    with pytest.raises(ValueError, match="width 100 is not a multiple of 8"):
        _eval_model("pegg", 1)(torch.zeros(1, 1, 96, 100))


@pytest.mark.parametrize("name", MODELS)
def test_wrong_channel_count_is_rejected(name):
    with pytest.raises(ValueError, match=r"expected input \(B, 4, H, W\), got \(1, 3, 64, 64\)"):
        _eval_model(name, 4)(torch.zeros(1, 3, 64, 64))


# --- behaviour -----------------------------------------------------------------------------


@pytest.mark.parametrize("name", MODELS)
def test_every_head_depends_on_the_input(name):
    model = _eval_model(name, 4)
    torch.manual_seed(1)
    a, b = _forward(model, 64, 4), _forward(model, 64, 4)
    for field, ma, mb in zip(GraspMaps._fields, a, b, strict=True):
        assert not torch.allclose(ma, mb), field


@pytest.mark.parametrize("name", MODELS)
def test_channels_last_gives_the_same_maps(name):
    model = _eval_model(name, 4)
    x = torch.randn(1, 4, 64, 64)
    with torch.no_grad():
        ref = model(x)
        out = model(x.contiguous(memory_format=torch.channels_last))
    for r, o in zip(ref, out, strict=True):
        torch.testing.assert_close(o, r, atol=1e-4, rtol=1e-4)


@pytest.mark.parametrize("name", MODELS)
def test_bf16_autocast_forward_is_finite_and_close(name):
    model = _eval_model(name, 4).to(memory_format=torch.channels_last)
    x = torch.randn(1, 4, 64, 64).contiguous(memory_format=torch.channels_last)
    with torch.no_grad():
        ref = model(x)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            out = model(x)
    for r, o in zip(ref, out, strict=True):
        assert o.shape == r.shape and torch.isfinite(o).all()
        assert (o.float() - r).abs().max() < 0.1 * r.abs().max() + 0.05


def test_grconvnet_dropout_is_random_in_training_and_off_in_eval():
    model = build_model("grconvnet", 1, dropout=0.5)
    x = torch.randn(2, 1, 32, 32)
    with torch.no_grad():
        model.train()
        assert not torch.equal(model(x).quality, model(x).quality)
        model.eval()
        assert torch.equal(model(x).quality, model(x).quality)


# --- PEGG-Net ablation knobs -----------------------------------------------------------------

ABLATIONS = [
    {"activation": a, "downsampling": d} for a in ("mish", "relu") for d in ("strided", "maxpool")
]


@pytest.mark.parametrize(
    "options", ABLATIONS, ids=lambda o: f"{o['activation']}-{o['downsampling']}"
)
def test_ablation_variant_keeps_the_parameter_count_and_keys(options):
    model = build_model("pegg", 4, **options)
    reference = build_model("pegg", 4)
    assert count_parameters(model) == 1_384_324
    assert model.state_dict().keys() == reference.state_dict().keys()


@pytest.mark.parametrize(
    "options", ABLATIONS, ids=lambda o: f"{o['activation']}-{o['downsampling']}"
)
def test_ablation_variant_trains_one_step_without_nan(options):
    torch.manual_seed(0)
    model = build_model("pegg", 1, **options)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    before = model.stem.conv.weight.detach().clone()
    loss = sum(m.square().mean() for m in model(torch.randn(2, 1, 64, 64)))
    loss.backward()
    optimizer.step()
    assert math.isfinite(loss.item())
    assert all(torch.isfinite(p).all() for p in model.parameters())
    assert not torch.equal(model.stem.conv.weight, before)


def test_pegg_activations_follow_the_option_and_dec4_is_always_relu():
    model = build_model("pegg", 1, activation="silu")
    assert isinstance(model.stem.act, nn.SiLU)
    assert isinstance(model.dec1.conv.act, nn.SiLU)
    assert isinstance(model.dec4.act, nn.ReLU)


def test_maxpool_downsampling_is_a_stride_1_conv_then_2x2_max_pool():
    down = build_model("pegg", 1, downsampling="maxpool").enc1.down
    assert down.conv.conv.stride == (1, 1)
    assert isinstance(down.pool, nn.MaxPool2d) and down.pool.kernel_size == 2


def test_unknown_downsampling_is_rejected():
    with pytest.raises(ValueError, match="unknown downsampling 'avgpool'.*strided, maxpool"):
        build_model("pegg", downsampling="avgpool")


# --- blocks --------------------------------------------------------------------------------


def test_spp_concatenates_pool13_pool9_pool5_then_input():
    x = torch.zeros(1, 1, 15, 15)
    x[0, 0, 7, 7] = 1.0  # a single spike spreads to a k x k square under a k x k max-pool
    out = SPP()(x)
    assert out.shape == (1, 4, 15, 15)
    assert out[0].sum(dim=(1, 2)).tolist() == [13 * 13, 9 * 9, 5 * 5, 1]
    torch.testing.assert_close(out[:, :1], F.max_pool2d(x, 13, stride=1, padding=6))


def test_mish_is_x_tanh_softplus_x():
    x = torch.tensor([-1.0, 0.0, 2.0])
    expected = [
        -1.0 * math.tanh(math.log1p(math.exp(-1.0))),
        0.0,
        2.0 * math.tanh(math.log1p(math.exp(2.0))),
    ]
    torch.testing.assert_close(make_activation("mish")(x), torch.tensor(expected))


@pytest.mark.parametrize(
    ("name", "cls"),
    [
        ("mish", nn.Mish),
        ("relu", nn.ReLU),
        ("silu", nn.SiLU),
        ("GELU", nn.GELU),
        ("leaky_relu", nn.LeakyReLU),
        ("elu", nn.ELU),
    ],
)
def test_make_activation_by_name(name, cls):
    assert type(make_activation(name)) is cls


def test_make_activation_rejects_unknown_names():
    with pytest.raises(ValueError, match="unknown activation 'swish2'.*mish"):
        make_activation("swish2")


def test_fit_to_size_crops_the_trailing_rows_and_replicates_the_last_column():
    x = torch.arange(12.0).reshape(1, 1, 4, 3)  # rows [0 1 2], [3 4 5], ...
    out = fit_to_size(x, (2, 4))
    assert out[0, 0].tolist() == [[0, 1, 2, 2], [3, 4, 5, 5]]


# --- summary -------------------------------------------------------------------------------


def test_count_flops_counts_a_multiply_add_as_two():
    conv = nn.Conv2d(2, 3, 1, bias=False)  # 2 * 3 multiply-adds per pixel, 4 x 5 pixels
    assert count_flops(conv, 2, (4, 5)) == 2 * 2 * 3 * 4 * 5


def test_count_flops_restores_the_training_mode():
    model = build_model("ggcnn", 1).train()
    count_flops(model, 1, 64)
    assert model.training


def test_model_summary_reports_parameters_gflops_and_output_shapes():
    text = model_summary(build_model("pegg", 4), 4, 64)
    assert "PEGGNet" in text and "1,384,324" in text
    assert "GFLOPs" in text and "out opening  (1, 1, 64, 64)" in text
