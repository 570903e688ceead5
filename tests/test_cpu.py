"""Specification of CPU detection and of the precision ``auto`` chooses from it."""

import platform
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from pegg import cpu
from pegg.cpu import auto_precision, cpu_line, detect_cpu, parse_cpuinfo
from pegg.inference.predictor import choose_precision
from pegg.training.run import resolve_precision

X86_BASE = "fpu sse sse2 ssse3 sse4_1 sse4_2 avx f16c fma avx2 bmi1 bmi2"
SAPPHIRE_RAPIDS = (
    f"{X86_BASE} avx512f avx512bw avx512vl avx512_vnni avx512_bf16 avx512_fp16 "
    "amx_bf16 amx_tile amx_int8"
)
ZEN4 = f"{X86_BASE} avx512f avx512bw avx512vl avx512_vnni avx512_bf16"
ZEN3 = f"{X86_BASE} sha_ni vaes vpclmulqdq"
SKYLAKE_X = f"{X86_BASE} avx512f avx512bw avx512vl"  # AVX-512 without bf16


def x86(model: str, vendor: str, flags: str, processors: int = 2) -> str:
    block = f"vendor_id\t: {vendor}\nmodel name\t: {model}\nflags\t\t: {flags}\n"
    return "\n".join(f"processor\t: {i}\n{block}" for i in range(processors))


ARM_NEOVERSE = """processor\t: 0
BogoMIPS\t: 50.00
Features\t: fp asimd evtstrm aes pmull sha1 sha2 crc32 atomics fphp asimdhp cpuid asimdrdm
CPU implementer\t: 0x41
CPU architecture: 8
CPU part\t: 0xd0c
"""
ARM_BF16 = ARM_NEOVERSE.replace("asimdrdm", "asimdrdm asimddp sve i8mm bf16")


@pytest.mark.parametrize(
    "text, want",
    [
        (x86("Intel(R) Xeon(R) Platinum 8480+", "GenuineIntel", SAPPHIRE_RAPIDS), "bf16"),
        (x86("AMD EPYC 9654 96-Core Processor", "AuthenticAMD", ZEN4), "bf16"),
        (x86("AMD EPYC 7763 64-Core Processor", "AuthenticAMD", ZEN3), "fp32"),
        (x86("Intel(R) Xeon(R) Gold 6148", "GenuineIntel", SKYLAKE_X), "fp32"),
        (ARM_NEOVERSE, "fp32"),
        (ARM_BF16, "bf16"),
    ],
    ids=[
        "sapphire-rapids-amx",
        "zen4-avx512-bf16",
        "zen3-avx2",
        "skylake-avx512",
        "arm",
        "arm-bf16",
    ],
)
def test_auto_takes_bf16_only_where_the_cpu_computes_it_natively(text, want):
    assert auto_precision(parse_cpuinfo(text)) == want


def test_a_sapphire_rapids_description_names_its_model_vendor_and_amx():
    info = parse_cpuinfo(x86("Intel(R) Xeon(R) Platinum 8480+", "GenuineIntel", SAPPHIRE_RAPIDS))
    assert (info.model, info.vendor) == ("Intel(R) Xeon(R) Platinum 8480+", "GenuineIntel")
    assert {"avx2", "avx512_bf16", "amx_bf16", "amx_int8"} <= set(info.instruction_sets)
    assert "sse2" not in info.instruction_sets  # only the sets that decide a network's speed


def test_an_arm_description_is_read_from_its_features_line():
    info = parse_cpuinfo(ARM_NEOVERSE)
    assert info.machine == "aarch64" and info.vendor == "ARM"
    assert "0x41" in info.model and "0xd0c" in info.model
    assert info.instruction_sets == ["asimd"] and not info.native_bf16


def test_this_machine_has_avx2_and_no_amx():
    # the project's machine is an AMD EPYC with AVX2 only (no AVX-512, no AMX)
    if platform.machine() != "x86_64" or "avx2" not in Path("/proc/cpuinfo").read_text():
        pytest.skip("not the project's x86 AVX2 machine")
    info = detect_cpu()
    assert info.source == "/proc/cpuinfo"
    assert "avx2" in info.instruction_sets
    assert not any(f.startswith("amx") for f in info.flags)
    line = cpu_line(info, precision="fp32")
    assert line.startswith(f"CPU: {info.model} ") and "avx2" in line
    assert line.endswith("precision: fp32")


def test_without_proc_cpuinfo_detection_falls_back_on_torch(tmp_path):
    info = detect_cpu(tmp_path / "missing")
    assert info.source == "torch" and info.model


def test_predictor_auto_is_fp32_on_an_avx2_cpu_and_bf16_with_amx(monkeypatch):
    zen3, spr = (
        parse_cpuinfo(x86("EPYC", "AuthenticAMD", ZEN3)),
        parse_cpuinfo(x86("Xeon", "GenuineIntel", SAPPHIRE_RAPIDS)),
    )
    monkeypatch.setattr(cpu, "detect_cpu", lambda *_: zen3)
    assert choose_precision("auto", "torch") == "fp32"
    assert choose_precision(None, "openvino") == "fp32"
    monkeypatch.setattr(cpu, "detect_cpu", lambda *_: spr)
    assert choose_precision("auto", "openvino") == "bf16"
    assert choose_precision("auto", "onnxruntime") == "fp32"  # no bf16 convolutions there
    assert choose_precision("auto", "openvino", exported="int8") == "int8"
    assert choose_precision("fp32", "openvino") == "fp32"  # a precision given is kept


@pytest.mark.parametrize("flags, want", [(ZEN3, "32-true"), (SAPPHIRE_RAPIDS, "bf16-mixed")])
def test_training_auto_is_resolved_before_the_trainer_and_logged(monkeypatch, caplog, flags, want):
    info = parse_cpuinfo(x86("Some CPU", "Vendor", flags))
    monkeypatch.setattr(cpu, "detect_cpu", lambda *_: info)
    cfg = OmegaConf.create({"trainer": {"accelerator": "cpu", "precision": "auto"}})
    with caplog.at_level("INFO", logger="pegg.training.run"):
        resolve_precision(cfg)
    assert cfg.trainer.precision == want
    (line,) = [r.getMessage() for r in caplog.records if r.getMessage().startswith("CPU:")]
    assert "Some CPU" in line and "avx2" in line and line.endswith(f"precision: {want} (auto)")


def test_a_training_precision_given_is_kept(monkeypatch):
    cfg = OmegaConf.create({"trainer": {"accelerator": "cpu", "precision": "bf16-mixed"}})
    resolve_precision(cfg)
    assert cfg.trainer.precision == "bf16-mixed"
