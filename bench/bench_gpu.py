"""The GPU check (``make bench-gpu``): what one CUDA GPU does with pegg, measured in one run.

    python bench/bench_gpu.py                          # on a CUDA machine: about 5 minutes
    python bench/bench_gpu.py --device cpu --quick     # the same code path on a CPU, in a minute

Four sections, each printed as a table as soon as it is measured (``--out`` also writes JSON):

1. **train**: PEGG-Net RGB-D training samples/s at ``--size`` (224) and batch ``--batch`` (8):
   fp32, bf16-mixed, bf16-mixed + channels_last, and the last under ``torch.compile``, each with
   a few untimed warm-up steps (compilation happens there) and the median of timed steps.
2. **loader**: the prepared synthetic loader (``data.prepared=true``, ``--workers`` processes,
   augmentation on) in samples/s, against the fastest training setting: below 1x, the GPU waits
   for data.
3. **inference**: single-frame network latency (batch 1, ``--size``): eager fp32, eager bf16,
   ``torch.compile`` (``reduce-overhead``: CUDA graphs), and ONNX Runtime with the CUDA and
   TensorRT execution providers where the installed onnxruntime offers them (rows it cannot run
   say why instead of a figure).
4. **recipe**: ``train.py experiment=paper/cornell_rgbd_224`` on the synthetic data (the paper's
   recipe: Adam at 1e-2, batch 8, augmentation), ``--recipe-batches`` batches of one epoch plus
   validation, end to end through Lightning, run twice (``B`` and ``2B`` batches) so that the
   difference gives seconds per batch without start-up, and the implied time of one paper epoch
   (1,000 batches).

Timings are medians on this machine in this run; they are never compared with other machines.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import torch
from bench_precision import make_step

from pegg.models import build_model

ROOT = Path(__file__).resolve().parents[1]
PAPER_EPOCH_BATCHES = 1000
CUDA_EP, TENSORRT_EP = "CUDAExecutionProvider", "TensorrtExecutionProvider"
TRAIN_SETTINGS = (
    # name, bf16 autocast, channels_last, torch.compile
    ("fp32", False, False, False),
    ("bf16-mixed", True, False, False),
    ("bf16 + channels_last", True, True, False),
    ("bf16 + channels_last + compile", True, True, True),
)


def synchronise(device: str) -> None:
    if device == "cuda":
        torch.cuda.synchronize()


def median_seconds(run: Callable[[], None], device: str, warmup: int, repeats: int) -> float:
    """Median wall time of ``run`` over ``repeats`` calls after ``warmup`` untimed ones."""
    for _ in range(warmup):
        run()
    synchronise(device)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        synchronise(device)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def training_step(
    device: str, size: int, batch: int, bf16: bool, channels_last: bool, compile_: bool
) -> Callable[[], float]:
    """One Adam step of a fresh PEGG-Net RGB-D on a fixed random batch, as the settings say
    (``bench_precision.make_step``)."""
    return make_step("pegg", 4, size, batch, bf16, device, channels_last, compile_)


def bench_train(args: argparse.Namespace) -> list[dict[str, Any]]:
    rows = []
    for name, bf16, channels_last, compile_ in TRAIN_SETTINGS:
        row: dict[str, Any] = {"setting": name}
        try:
            step = training_step(args.device, args.size, args.batch, bf16, channels_last, compile_)
            warmup = args.warmup + (3 if compile_ else 0)
            seconds = median_seconds(step, args.device, warmup, args.steps)
            row.update(step_ms=1000 * seconds, samples_per_s=args.batch / seconds)
        except Exception as error:  # a setting this machine cannot run is reported, not fatal
            row["error"] = f"{type(error).__name__}: {str(error).splitlines()[0][:120]}"
        rows.append(row)
        print_row(row, ("setting", "step_ms", "samples_per_s"))
    fp32 = rows[0].get("samples_per_s")
    for row in rows:
        if fp32 and "samples_per_s" in row:
            row["x_fp32"] = row["samples_per_s"] / fp32
    return rows


def synthetic_module(args: argparse.Namespace, root: Path) -> Any:
    """The synthetic datamodule the loader section reads; its ``prepare_data`` generates the
    scenes under ``root`` (the recipe run then finds them, generated with the same arguments)."""
    from pegg.data.datamodules import SyntheticDataModule

    module = SyntheticDataModule(
        root=root,
        format="jacquard",
        scenes=args.scenes,
        size=args.scene_size,
        objects=(1, 4),
        background="cluttered",
        workers=args.workers,
        input_size=args.size,
        batch_size=args.batch,
        num_workers=args.workers,
        prepared=True,
        augment=True,
        batches_per_epoch=args.loader_batches,
    )
    module.prepare_data()
    return module


def bench_loader(args: argparse.Namespace, module: Any, train_rate: float | None) -> dict[str, Any]:
    module.setup("fit")
    start = time.perf_counter()
    batches = 0
    for batch in module.train_dataloader():
        if args.device == "cuda":
            batch[0].to("cuda", non_blocking=True)
        batches += 1
    seconds = time.perf_counter() - start
    row: dict[str, Any] = {
        "workers": args.workers,
        "batches": batches,
        "samples_per_s": batches * args.batch / seconds,
    }
    if train_rate:
        row["x_train"] = row["samples_per_s"] / train_rate
        row["gpu_waits"] = row["x_train"] < 1.0
    print_row(row, ("workers", "batches", "samples_per_s", "x_train", "gpu_waits"))
    return row


def onnx_session(net: torch.nn.Module, size: int, provider: str, work: Path) -> Callable[[], Any]:
    """A closure running ``net`` exported to ONNX under ONNX Runtime's ``provider``."""
    import numpy as np
    import onnxruntime as ort

    if provider not in ort.get_available_providers():
        raise RuntimeError(f"{provider} not in this onnxruntime ({ort.get_available_providers()})")
    path = work / "pegg.onnx"
    if not path.exists():
        dummy = torch.randn(1, 4, size, size)
        torch.onnx.export(net.cpu(), (dummy,), str(path), input_names=["x"], dynamo=False)
    options: dict[str, Any] = {}
    if provider == TENSORRT_EP:
        options = {"trt_engine_cache_enable": True, "trt_engine_cache_path": str(work)}
    session = ort.InferenceSession(str(path), providers=[(provider, options)])
    if session.get_providers()[0] != provider:
        raise RuntimeError(f"{provider} did not load (running on {session.get_providers()[0]})")
    frame = np.random.default_rng(0).standard_normal((1, 4, size, size)).astype(np.float32)
    return lambda: session.run(None, {"x": frame})


def bench_inference(args: argparse.Namespace, work: Path) -> list[dict[str, Any]]:
    torch.manual_seed(0)
    net = build_model("pegg", in_channels=4).eval()
    x = torch.randn(1, 4, args.size, args.size)
    rows = []

    def torch_run(model: Any, bf16: bool) -> Callable[[], Any]:
        model = model.to(args.device)
        frame = x.to(args.device)
        autocast = torch.autocast(args.device, dtype=torch.bfloat16) if bf16 else nullcontext()

        def run() -> Any:
            with torch.inference_mode(), autocast:
                return model(frame)

        return run

    mode = "reduce-overhead" if args.device == "cuda" else "default"
    runs: list[tuple[str, Callable[[], Callable[[], Any]]]] = [
        ("eager fp32", lambda: torch_run(net, False)),
        ("eager bf16", lambda: torch_run(net, True)),
        ("compiled fp32", lambda: torch_run(torch.compile(net, mode=mode), False)),
        ("onnxruntime cuda", lambda: onnx_session(net, args.size, CUDA_EP, work)),
        ("onnxruntime tensorrt", lambda: onnx_session(net, args.size, TENSORRT_EP, work)),
    ]
    for name, make in runs:
        row: dict[str, Any] = {"run": name}
        try:
            seconds = median_seconds(make(), args.device, args.warmup + 2, args.repeats)
            row["latency_ms"] = 1000 * seconds
        except Exception as error:
            row["error"] = f"{type(error).__name__}: {str(error).splitlines()[0][:120]}"
        rows.append(row)
        print_row(row, ("run", "latency_ms"))
    return rows


def recipe_run(args: argparse.Namespace, root: Path, run_dir: Path, batches: int) -> float:
    """Wall seconds of ``train.py experiment=paper/cornell_rgbd_224`` for one epoch of
    ``batches`` batches (plus validation) on the synthetic set; raises with its last line."""
    command = [
        sys.executable,
        str(ROOT / "train.py"),
        "experiment=paper/cornell_rgbd_224",
        "data=synthetic",
        "~data.split",  # Cornell's object-wise split; the synthetic set is cut as Jacquard
        f"data.root={root}",
        f"data.scenes={args.scenes}",
        f"data.size={args.scene_size}",
        f"data.input_size={args.size}",
        f"data.num_workers={args.workers}",
        f"data.batches_per_epoch={batches}",
        "data.prepared=true",
        "trainer.max_epochs=1",
        f"trainer={'gpu' if args.device == 'cuda' else 'cpu'}",
        "logger=none",
        "test=false",
        f"hydra.run.dir={run_dir}",
    ]
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    result = run_dir / "result.json"
    if done.returncode != 0 or json.loads(result.read_text()).get("status") != "ok":
        last = (done.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise RuntimeError(f"train.py exited {done.returncode}: {last[:200]}")
    return seconds


def bench_recipe(args: argparse.Namespace, root: Path, work: Path) -> dict[str, Any]:
    """The paper recipe end to end, twice (``B`` and ``2B`` batches): the difference is the
    time of ``B`` training batches without start-up and validation."""
    batches = args.recipe_batches
    row: dict[str, Any] = {"batches": batches}
    try:
        short = recipe_run(args, root, work / "recipe_short", batches)
        long = recipe_run(args, root, work / "recipe_long", 2 * batches)
        per_batch = max(long - short, 0.0) / batches
        row.update(
            wall_s=long,
            startup_and_val_s=short - batches * per_batch,
            s_per_batch=per_batch,
            paper_epoch_min=per_batch * PAPER_EPOCH_BATCHES / 60,
        )
    except Exception as error:
        row["error"] = str(error)
    print_row(row, ("batches", "s_per_batch", "paper_epoch_min", "startup_and_val_s", "wall_s"))
    return row


def print_row(row: dict[str, Any], keys: tuple[str, ...]) -> None:
    cells = []
    for key in keys:
        if key in row:
            value = row[key]
            cells.append(f"{key}={value:.2f}" if isinstance(value, float) else f"{key}={value}")
    if "error" in row:
        cells.append(f"not run: {row['error']}")
    print("  " + "  ".join(cells), flush=True)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda", choices=("cuda", "cpu"))
    parser.add_argument("--quick", action="store_true", help="tiny sizes: checks the code path")
    parser.add_argument("--size", type=int, default=224, help="network input side (px)")
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--steps", type=int, default=20, help="timed training steps")
    parser.add_argument("--repeats", type=int, default=100, help="timed inference frames")
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--workers", type=int, default=8, help="loader / generator processes")
    parser.add_argument("--scenes", type=int, default=64, help="generated synthetic scenes")
    parser.add_argument("--scene-size", type=int, default=256, help="their image side (px)")
    parser.add_argument("--loader-batches", type=int, default=100)
    parser.add_argument("--recipe-batches", type=int, default=100)
    parser.add_argument("--sections", nargs="+", default=["train", "loader", "inference", "recipe"])
    parser.add_argument("--out", type=Path, help="also write the figures as JSON")
    args = parser.parse_args(argv)
    if args.quick:
        args.size, args.batch, args.steps, args.repeats, args.warmup = 64, 2, 2, 3, 1
        args.workers, args.scenes, args.scene_size = 1, 6, 96
        args.loader_batches, args.recipe_batches = 4, 4
    if args.device == "cuda" and not torch.cuda.is_available():
        parser.error("--device cuda: no CUDA GPU here (use --device cpu for the CPU path)")
    return args


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = parse_args(argv)
    os.environ.setdefault("WANDB_MODE", "offline")
    device_name = torch.cuda.get_device_name() if args.device == "cuda" else "cpu"
    print(f"pegg GPU check on {device_name}, torch {torch.__version__}", flush=True)
    report: dict[str, Any] = {"device": device_name, "torch": torch.__version__, "args": vars(args)}
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="pegg-bench-gpu-") as tmp:
        work = Path(tmp)
        if "train" in args.sections:
            print(f"train: PEGG-Net RGB-D, {args.size} px, batch {args.batch}", flush=True)
            report["train"] = bench_train(args)
        rates = [row["samples_per_s"] for row in report.get("train", []) if "samples_per_s" in row]
        root = work / "synthetic"
        if {"loader", "recipe"} & set(args.sections):
            print(f"generating {args.scenes} synthetic scenes and their prepared copy", flush=True)
            module = synthetic_module(args, root)
        if "loader" in args.sections:
            print("loader: prepared synthetic set, augmentation on", flush=True)
            report["loader"] = bench_loader(args, module, max(rates) if rates else None)
        if "inference" in args.sections:
            print(f"inference: batch 1, {args.size} px", flush=True)
            report["inference"] = bench_inference(args, work)
        if "recipe" in args.sections:
            print("recipe: experiment=paper/cornell_rgbd_224 on synthetic data", flush=True)
            report["recipe"] = bench_recipe(args, root, work)
    report["total_s"] = time.perf_counter() - started
    print(f"done in {report['total_s']:.0f} s", flush=True)
    if args.out:
        args.out.write_text(json.dumps(report, indent=2, default=str))
    return report


if __name__ == "__main__":
    main()
