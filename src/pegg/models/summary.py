"""Model size and cost: parameter count, forward FLOPs, and a short printable summary."""

from __future__ import annotations

from typing import Any

import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from pegg.scale import TrainingScale

__all__ = ["count_flops", "count_parameters", "model_summary"]


def count_parameters(model: nn.Module, trainable_only: bool = False) -> int:
    """Number of parameters (all, or only those with `requires_grad`)."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad or not trainable_only)


def _sides(input_size: int | tuple[int, int]) -> tuple[int, int]:
    if isinstance(input_size, int):
        return input_size, input_size
    return int(input_size[0]), int(input_size[1])


def _probe(model: nn.Module, in_channels: int, input_size: int | tuple[int, int]) -> torch.Tensor:
    """A zero input of batch 1 on the model's device and dtype."""
    p = next(model.parameters(), None)
    device, dtype = (p.device, p.dtype) if p is not None else ("cpu", torch.float32)
    return torch.zeros(1, in_channels, *_sides(input_size), device=device, dtype=dtype)


def _eval_forward(model: nn.Module, x: torch.Tensor, counter: FlopCounterMode) -> Any:
    """One counted eval-mode, no-grad forward; the model's training mode is restored afterwards."""
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad(), counter:
            return model(x)
    finally:
        model.train(was_training)


def count_flops(model: nn.Module, in_channels: int, input_size: int | tuple[int, int]) -> int:
    """Forward FLOPs for one `(1, in_channels, H, W)` input (a multiply-add counts as 2).

    `input_size` is a side or `(H, W)` in pixels; counted by `FlopCounterMode` in eval mode.
    """
    counter = FlopCounterMode(display=False)
    _eval_forward(model, _probe(model, in_channels, input_size), counter)
    return int(counter.get_total_flops())


def model_summary(
    model: nn.Module,
    in_channels: int,
    input_size: int | tuple[int, int],
    scale: TrainingScale | None = None,
) -> str:
    """A short table: model name, input shape, parameters, GFLOPs, each output's shape and,
    when known, the ``scale`` it is trained at (metres per input pixel, :mod:`pegg.scale`)."""
    x = _probe(model, in_channels, input_size)
    counter = FlopCounterMode(display=False)
    out = _eval_forward(model, x, counter)
    names = getattr(out, "_fields", [f"output{i}" for i in range(len(out))])
    rows = [
        ("model", type(model).__name__),
        ("input", str(tuple(x.shape))),
        ("parameters", f"{count_parameters(model):,}"),
        ("GFLOPs", f"{counter.get_total_flops() / 1e9:.2f}"),
        *((f"out {name}", str(tuple(t.shape))) for name, t in zip(names, out, strict=True)),
        *([("scale", scale.describe())] if scale is not None else []),
    ]
    width = max(len(key) for key, _ in rows)
    return "\n".join(f"{key:<{width}}  {value}" for key, value in rows)
