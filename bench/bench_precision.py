"""Training-step time of a model in fp32 against bf16 autocast + channels_last, side by side.

    python bench/bench_precision.py                    # PEGG-Net, RGB-D, 224 px, batch 8
    python bench/bench_precision.py --model grconvnet --size 128 --steps 6

Each setting runs ``--warmup`` untimed and ``--steps`` timed optimiser steps (forward, loss,
backward, Adam) on random inputs, alternating between settings so that load on the machine
affects both alike; prints the median seconds per step and the speed-up over fp32. This is what
``trainer=cpu`` (bf16-mixed) with ``channels_last=true`` does in training.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from contextlib import nullcontext

import torch

from pegg.losses import build_loss
from pegg.models import build_model


def make_step(
    model_name: str,
    channels: int,
    size: int,
    batch: int,
    fast: bool,
    device: str,
    channels_last: bool | None = None,
    compile_: bool = False,
):
    """A closure running one Adam step of a fresh model on a fixed random batch and returning
    its seconds: in fp32, or with ``fast`` in bf16 autocast (+ ``channels_last``, which follows
    ``fast`` unless given); ``compile_``: through ``torch.compile`` (``bench_gpu.py``)."""
    torch.manual_seed(0)
    net = build_model(model_name, in_channels=channels).to(device)
    criterion = build_loss("smooth_l1")
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    x = torch.randn(batch, channels, size, size, device=device)
    target = torch.rand(batch, 4, size, size, device=device)
    if fast if channels_last is None else channels_last:
        net = net.to(memory_format=torch.channels_last)
        x = x.contiguous(memory_format=torch.channels_last)
    forward = torch.compile(net) if compile_ else net
    autocast = torch.autocast(device, dtype=torch.bfloat16) if fast else nullcontext()

    def step() -> float:
        start = time.perf_counter()
        with autocast:
            pred = forward(x)
        loss, _ = criterion(pred, target)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        if device == "cuda":
            torch.cuda.synchronize()
        return time.perf_counter() - start

    return step


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="pegg")
    parser.add_argument("--channels", type=int, default=4)
    parser.add_argument("--size", type=int, default=224)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    args = parser.parse_args(argv)
    torch.set_num_threads(os.cpu_count() or 1)

    settings = {"fp32": False, "bf16 + channels_last": True}
    steps = {
        name: make_step(args.model, args.channels, args.size, args.batch, fast, args.device)
        for name, fast in settings.items()
    }
    for _ in range(args.warmup):
        for step in steps.values():
            step()
    times: dict[str, list[float]] = {name: [] for name in settings}
    for _ in range(args.steps):
        for name, step in steps.items():
            times[name].append(step())

    print(
        f"{args.model}, {args.channels} channels, {args.size} px, batch {args.batch}, "
        f"{args.device}, {torch.get_num_threads()} threads, median of {args.steps} steps"
    )
    base = statistics.median(times["fp32"])
    for name, values in times.items():
        median = statistics.median(values)
        print(f"  {name:22s} {median:7.3f} s/step   x{base / median:4.2f} vs fp32")


if __name__ == "__main__":
    main()
