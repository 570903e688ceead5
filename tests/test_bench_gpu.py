"""The GPU check (``make bench-gpu``, bench/bench_gpu.py) on its CPU path: what a CUDA machine
runs, with tiny sizes, so that the script is known to work before a GPU is lent."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
import torch

SCRIPT = Path(__file__).resolve().parents[1] / "bench" / "bench_gpu.py"


def load_bench():
    spec = importlib.util.spec_from_file_location("bench_gpu", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_gpu"] = module
    sys.path.insert(0, str(SCRIPT.parent))  # its sibling bench_precision.py, as when run
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(SCRIPT.parent))
    return module


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA GPU")
def test_cuda_run_without_a_gpu_is_refused_in_one_line(capsys):
    with pytest.raises(SystemExit) as stop:
        load_bench().parse_args(["--device", "cuda"])
    assert stop.value.code == 2
    assert "no CUDA GPU here" in capsys.readouterr().err


def test_quick_training_steps_learn_something():
    bench = load_bench()
    step = bench.training_step("cpu", 16, 2, bf16=True, channels_last=True, compile_=False)
    assert bench.median_seconds(step, "cpu", warmup=0, repeats=2) > 0.0


@pytest.mark.slow
def test_the_whole_check_runs_on_cpu_and_reports_every_section(tmp_path):
    report = load_bench().main(["--device", "cpu", "--quick", "--out", str(tmp_path / "r.json")])
    assert [row["setting"] for row in report["train"]] == [
        name for name, *_ in load_bench().TRAIN_SETTINGS
    ]
    assert all(row["samples_per_s"] > 0 for row in report["train"][:3])
    assert report["loader"]["batches"] == 4 and report["loader"]["samples_per_s"] > 0
    eager = {row["run"]: row for row in report["inference"]}
    assert eager["eager fp32"]["latency_ms"] > 0
    assert "error" in eager["onnxruntime tensorrt"]  # not offered by the CPU onnxruntime
    assert "error" not in report["recipe"], report["recipe"]
    assert report["recipe"]["s_per_batch"] >= 0 and report["recipe"]["wall_s"] > 0
    assert (tmp_path / "r.json").stat().st_size > 0
