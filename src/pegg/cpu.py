"""The CPU this process runs on, and the precision it computes fastest in.

:func:`detect_cpu` reads the model name, the vendor and the instruction sets that matter for
inference and training (AVX2, AVX-512 and its bf16 / VNNI extensions, AMX, ARM's NEON / SVE /
bf16) from ``/proc/cpuinfo`` on Linux, and falls back elsewhere on ``platform`` and PyTorch's
``torch.backends.cpu.get_cpu_capability()`` (``AVX2``, ``AVX512``, ``DEFAULT``...).

:func:`auto_precision` is the rule behind every ``precision=auto``: bf16 only where the CPU has
native bf16 arithmetic (``amx_bf16`` or ``avx512_bf16`` on x86, ``bf16`` on ARM), fp32
otherwise. Emulated bf16 (AVX2, plain AVX-512) converts every value and is slower than fp32 on
such CPUs (docs/benchmarks.md), so it is never chosen there. :func:`resolve_precision` applies
it to inference precisions (``fp32`` / ``bf16`` / ``int8``), :func:`resolve_trainer_precision`
to Lightning's (``32-true`` / ``bf16-mixed``).
"""

from __future__ import annotations

import platform
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "AUTO",
    "NATIVE_BF16_FLAGS",
    "CpuInfo",
    "auto_precision",
    "cpu_line",
    "detect_cpu",
    "parse_cpuinfo",
    "resolve_precision",
    "resolve_trainer_precision",
]

AUTO = "auto"
NATIVE_BF16_FLAGS = ("amx_bf16", "avx512_bf16", "bf16")
"""``/proc/cpuinfo`` flags of native bf16 arithmetic: x86 AMX and AVX512-BF16, ARM's BF16."""
REPORTED_FLAGS = (
    "avx",
    "avx2",
    "fma",
    "f16c",
    "avx512f",
    "avx512bw",
    "avx512vl",
    "avx512_vnni",
    "avx512_bf16",
    "avx512_fp16",
    "avx_vnni",
    "amx_tile",
    "amx_bf16",
    "amx_int8",
    "asimd",
    "asimddp",
    "sve",
    "sve2",
    "bf16",
    "i8mm",
)
"""The instruction sets named in a CPU line (what decides a network's speed), in this order."""
CPUINFO = Path("/proc/cpuinfo")


@dataclass(frozen=True)
class CpuInfo:
    """A CPU: ``model`` name, ``vendor``, ``machine`` (``x86_64``, ``aarch64``...), the
    instruction-set ``flags`` it reports and ``source`` (``/proc/cpuinfo`` or ``torch``: where
    they were read)."""

    model: str
    vendor: str
    machine: str
    flags: frozenset[str]
    source: str

    @property
    def instruction_sets(self) -> list[str]:
        """The flags of :data:`REPORTED_FLAGS` this CPU has, in that order."""
        return [f for f in REPORTED_FLAGS if f in self.flags]

    @property
    def native_bf16(self) -> bool:
        """Whether the CPU computes in bf16 natively (:data:`NATIVE_BF16_FLAGS`)."""
        return any(f in self.flags for f in NATIVE_BF16_FLAGS)


def parse_cpuinfo(text: str, machine: str | None = None) -> CpuInfo:
    """A :class:`CpuInfo` from the text of ``/proc/cpuinfo`` (x86's ``model name`` /
    ``vendor_id`` / ``flags``, ARM's ``CPU implementer`` / ``Features``; the first processor's
    fields, all processors' flags)."""
    fields: dict[str, str] = {}
    flags: set[str] = set()
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if not sep:
            continue
        key, value = key.strip().lower(), value.strip()
        fields.setdefault(key, value)
        if key in ("flags", "features"):
            flags.update(value.lower().split())
    arm = "features" in fields and "flags" not in fields
    model = fields.get("model name") or fields.get("hardware") or fields.get("cpu part") or ""
    if arm and not fields.get("model name"):
        model = f"ARM CPU implementer {fields.get('cpu implementer', '?')} part {model or '?'}"
    vendor = fields.get("vendor_id") or ("ARM" if arm else "")
    machine = machine or ("aarch64" if arm else platform.machine())
    return CpuInfo(
        model or "unknown CPU", vendor or "unknown", machine, frozenset(flags), str(CPUINFO)
    )


def _from_torch() -> CpuInfo:
    """The fallback of a system without ``/proc/cpuinfo``: PyTorch's capability level
    (``AVX2``, ``AVX512``...) as flags, ``platform``'s names."""
    import torch

    capability = str(torch.backends.cpu.get_cpu_capability()).lower()
    flags = {"avx2": {"avx2"}, "avx512": {"avx2", "avx512f"}}.get(capability, set())
    if capability.startswith("sve"):
        flags = {"asimd", "sve"}
    model = platform.processor() or platform.machine() or "unknown CPU"
    return CpuInfo(
        model, platform.system() or "unknown", platform.machine(), frozenset(flags), "torch"
    )


def detect_cpu(cpuinfo: str | Path = CPUINFO) -> CpuInfo:
    """This machine's CPU, from ``cpuinfo`` (Linux) or else PyTorch and ``platform``."""
    try:
        text = Path(cpuinfo).read_text(errors="replace")
    except OSError:
        return _from_torch()
    info = parse_cpuinfo(text)
    return info if info.flags else _from_torch()


def auto_precision(cpu: CpuInfo | None = None) -> str:
    """``bf16`` where ``cpu`` (default: this one) has native bf16, else ``fp32``."""
    return "bf16" if (cpu or detect_cpu()).native_bf16 else "fp32"


def resolve_precision(precision: str | None, cpu: CpuInfo | None = None) -> str:
    """An inference precision with ``auto`` (or ``None``) resolved by :func:`auto_precision`;
    any other value is returned as given."""
    return auto_precision(cpu) if precision in (None, AUTO) else str(precision)


def resolve_trainer_precision(
    precision: str | int, accelerator: str = "cpu", cpu: CpuInfo | None = None
) -> str | int:
    """Lightning's ``precision`` with ``auto`` resolved: on the CPU ``bf16-mixed`` where it has
    native bf16 and ``32-true`` otherwise; on a GPU ``bf16-mixed`` where CUDA supports it;
    any other value is returned as given."""
    if precision != AUTO:
        return precision
    if str(accelerator) in ("gpu", "cuda") or (str(accelerator) == "auto" and _cuda()):
        import torch

        return "bf16-mixed" if torch.cuda.is_bf16_supported() else "32-true"
    return "bf16-mixed" if auto_precision(cpu) == "bf16" else "32-true"


def _cuda() -> bool:
    from pegg.devices import resolve_device  # torch only when asked

    return resolve_device("auto").type == "cuda"


def cpu_line(cpu: CpuInfo | None = None, precision: str | None = None) -> str:
    """One line naming the CPU, its instruction sets and (given) the precision that runs:
    ``CPU: AMD EPYC (AuthenticAMD, x86_64); instruction sets: avx avx2 fma f16c; native bf16:
    no; precision: fp32``."""
    cpu = cpu or detect_cpu()
    sets = " ".join(cpu.instruction_sets) or "none of " + "/".join(REPORTED_FLAGS[:3])
    line = (
        f"CPU: {cpu.model} ({cpu.vendor}, {cpu.machine}); instruction sets: {sets}; "
        f"native bf16: {'yes' if cpu.native_bf16 else 'no'}"
    )
    return line if precision is None else f"{line}; precision: {precision}"
