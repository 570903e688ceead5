"""Forward latency of every registered model (batch 1, eval mode, no grad), relative to PEGG-Net.

    python bench/bench_models.py                       # 224 and 480 px, RGB-D, fastest device
    python bench/bench_models.py --sizes 224 304 320 480 --repeats 20 --device cpu

Prints one table: parameters, then for each input side the median latency in milliseconds over
`--repeats` timed forwards (after `--warmup` untimed ones), the ratio to PEGG-Net's latency at
that side, and the forward GFLOPs (a multiply-add counts as 2).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from contextlib import nullcontext

import torch

from pegg.models import available_models, build_model, count_flops, count_parameters


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[224, 480], help="input sides, px")
    parser.add_argument("--repeats", type=int, default=10, help="timed forwards per model and side")
    parser.add_argument("--warmup", type=int, default=3, help="untimed forwards before timing")
    parser.add_argument(
        "--channels", type=int, default=4, help="input channels (1 D, 3 RGB, 4 RGB-D)"
    )
    parser.add_argument(
        "--models", nargs="+", default=available_models(), choices=available_models()
    )
    parser.add_argument(
        "--device", default="cuda" if torch.cuda.is_available() else "cpu", help="cpu or cuda"
    )
    parser.add_argument("--threads", type=int, default=os.cpu_count(), help="CPU threads")
    parser.add_argument("--channels-last", action="store_true", help="channels_last memory format")
    parser.add_argument("--bf16", action="store_true", help="bfloat16 autocast")
    return parser.parse_args(argv)


def time_forward(
    model: torch.nn.Module, x: torch.Tensor, repeats: int, warmup: int, bf16: bool
) -> float:
    """Median wall-clock milliseconds of one forward of `x`."""
    sync = torch.cuda.synchronize if x.device.type == "cuda" else (lambda: None)
    autocast = torch.autocast(x.device.type, dtype=torch.bfloat16) if bf16 else nullcontext()
    times = []
    with torch.no_grad(), autocast:
        for i in range(warmup + repeats):
            sync()
            start = time.perf_counter()
            model(x)
            sync()
            if i >= warmup:
                times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    memory_format = torch.channels_last if args.channels_last else torch.contiguous_format
    results: dict[str, dict[int, tuple[float, float]]] = {}
    params: dict[str, int] = {}
    for name in args.models:
        torch.manual_seed(0)
        model = build_model(name, args.channels).eval().to(device, memory_format=memory_format)
        params[name] = count_parameters(model)
        results[name] = {}
        for side in args.sizes:
            x = torch.randn(1, args.channels, side, side, device=device)
            x = x.contiguous(memory_format=memory_format)
            ms = time_forward(model, x, args.repeats, args.warmup, args.bf16)
            results[name][side] = (ms, count_flops(model, args.channels, side) / 1e9)

    label = torch.cuda.get_device_name(device) if device.type == "cuda" else f"cpu x{args.threads}"
    print(
        f"device {label}, {args.channels} channels, batch 1, median of {args.repeats} "
        f"(warm-up {args.warmup}), channels_last={args.channels_last}, bf16={args.bf16}"
    )
    header = f"{'model':<10} {'params':>10}" + "".join(
        f" | {f'{s} ms':>9} {'x pegg':>6} {'GFLOPs':>6}" for s in args.sizes
    )
    print(header)
    print("-" * len(header))
    for name in args.models:
        row = f"{name:<10} {params[name]:>10,}"
        for side in args.sizes:
            ms, gflops = results[name][side]
            ratio = f"{ms / results['pegg'][side][0]:.2f}" if "pegg" in results else "-"
            row += f" | {ms:>9.1f} {ratio:>6} {gflops:>6.2f}"
        print(row)


if __name__ == "__main__":
    main()
