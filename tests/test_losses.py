"""Specification of `pegg.losses`: sum of four mean-reduced Smooth L1 / MSE terms."""

from __future__ import annotations

import pytest
import torch

from pegg.losses import GraspLoss, build_loss
from pegg.models import GraspMaps


def _case() -> tuple[GraspMaps, torch.Tensor]:
    """Prediction minus target: quality 0.5, cos 2.0, sin 0, opening 0.5 on one half, 2.0 on the
    other (2 x 2 maps, batch 1)."""
    target = torch.rand(1, 4, 2, 2)
    diff = torch.zeros(1, 4, 2, 2)
    diff[:, 0] = 0.5
    diff[:, 1] = -2.0
    diff[:, 3, 0] = 0.5
    diff[:, 3, 1] = 2.0
    pred = target + diff
    return GraspMaps(*pred.split(1, dim=1)), target


def test_smooth_l1_beta_1_on_known_differences():
    # |d| = 0.5 < beta: 0.5 * 0.5**2 = 0.125; |d| = 2.0: 2.0 - 0.5 = 1.5
    total, terms = GraspLoss("smooth_l1", beta=1.0)(*_case())
    expected = {"quality": 0.125, "cos": 1.5, "sin": 0.0, "opening": (0.125 + 1.5) / 2}
    assert terms.keys() == expected.keys()
    for name, value in expected.items():
        assert terms[name].item() == pytest.approx(value, abs=1e-6), name
    assert total.item() == pytest.approx(0.125 + 1.5 + 0.8125, abs=1e-6)


def test_smooth_l1_beta_scales_the_quadratic_zone():
    # beta 0.5: |d| = 0.5 -> 0.5 - 0.25 = 0.25 (linear); |d| = 2.0 -> 2.0 - 0.25 = 1.75
    _, terms = GraspLoss("smooth_l1", beta=0.5)(*_case())
    assert terms["quality"].item() == pytest.approx(0.25, abs=1e-6)
    assert terms["cos"].item() == pytest.approx(1.75, abs=1e-6)


def test_mse_on_known_differences():
    total, terms = GraspLoss("mse")(*_case())
    expected = {"quality": 0.25, "cos": 4.0, "sin": 0.0, "opening": (0.25 + 4.0) / 2}
    for name, value in expected.items():
        assert terms[name].item() == pytest.approx(value, abs=1e-6), name
    assert total.item() == pytest.approx(6.375, abs=1e-6)


def test_bf16_predictions_give_a_float32_loss():
    pred, target = _case()
    total, _ = GraspLoss()(GraspMaps(*(m.bfloat16() for m in pred)), target.bfloat16())
    assert total.dtype == torch.float32


def test_loss_backpropagates_into_every_map_that_differs_from_its_target():
    pred, target = _case()
    pred = GraspMaps(*(m.clone().requires_grad_() for m in pred))
    GraspLoss()(pred, target)[0].backward()
    assert [bool(m.grad.abs().sum() > 0) for m in pred] == [True, True, False, True]


def test_target_with_wrong_channel_count_is_rejected():
    pred, target = _case()
    with pytest.raises(ValueError, match=r"target must be \(B, 4, H, W\).*got \(1, 3, 2, 2\)"):
        GraspLoss()(pred, target[:, :3])


def test_prediction_of_another_size_is_rejected():
    pred, target = _case()
    pred = pred._replace(opening=torch.zeros(1, 1, 3, 2))
    with pytest.raises(
        ValueError, match=r"prediction 'opening' must be \(1, 1, 2, 2\).*\(1, 1, 3, 2\)"
    ):
        GraspLoss()(pred, target)


def test_build_loss_by_name():
    loss = build_loss("mse")
    assert isinstance(loss, GraspLoss) and loss.kind == "mse"
    assert build_loss("smooth_l1", beta=0.5).beta == 0.5


def test_build_loss_rejects_unknown_kind_and_options():
    with pytest.raises(ValueError, match="unknown loss kind 'l1'.*smooth_l1, mse"):
        build_loss("l1")
    with pytest.raises(ValueError, match="unknown option.*reduction"):
        build_loss("mse", reduction="sum")


def test_map_weights_scale_their_terms_in_the_total_only():
    # opening weight 10, cos weight 0: 0.125 + 0 * 1.5 + 0 + 10 * 0.8125; terms stay unweighted
    total, terms = build_loss("smooth_l1", weights={"opening": 10, "cos": 0})(*_case())
    assert total.item() == pytest.approx(0.125 + 8.125, abs=1e-5)
    assert terms["opening"].item() == pytest.approx(0.8125, abs=1e-6)
    assert terms["cos"].item() == pytest.approx(1.5, abs=1e-6)


def test_map_weights_name_known_maps_and_non_negative_numbers():
    with pytest.raises(ValueError, match=r"unknown map\(s\) 'width'; expected some of: quality"):
        build_loss("mse", weights={"width": 2.0})
    with pytest.raises(ValueError, match=r"expected finite numbers >= 0"):
        build_loss("mse", weights={"opening": -1.0})
    with pytest.raises(ValueError, match=r"expected finite numbers >= 0"):
        build_loss("mse", weights={"opening": float("nan")})
