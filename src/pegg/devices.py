"""The one check of a torch device name (``cpu``, ``cuda``, ``cuda:1``, ``mps``, ``auto``).

Every command and config that takes a device asks :func:`device_problem` before any work and
turns its answer into its own error (a ``pegg: configuration error`` naming the flag or key);
:func:`resolve_device` turns ``auto`` into CUDA where it is available.
"""

from __future__ import annotations

import torch

__all__ = ["device_problem", "resolve_device"]


def device_problem(text: str, flag: str = "--device") -> str | None:
    """Why the device ``text`` cannot run here, a sentence naming ``flag`` (a command's option,
    or a config key such as ``device``; ``None``: it can). ``auto`` always can
    (:func:`resolve_device`)."""
    if text == "auto":
        return None
    cpu = f"{flag} cpu" if flag.startswith("-") else f"{flag}=cpu"
    try:
        device = torch.device(text)
    except (RuntimeError, TypeError):
        return f"{flag} {text!r} is not a torch device; expected e.g. cpu, cuda or cuda:1"
    if device.type == "cuda":
        if not torch.cuda.is_available():
            why = "torch is built without CUDA" if torch.version.cuda is None else "no GPU visible"
            return f"{flag} {text}: CUDA is not available here ({why}); use {cpu}"
        if device.index is not None and device.index >= torch.cuda.device_count():
            return f"{flag} {text}: this machine has {torch.cuda.device_count()} CUDA device(s)"
    if device.type == "mps" and not torch.backends.mps.is_available():
        return f"{flag} {text}: MPS is not available here; use {cpu}"
    return None


def resolve_device(text: str) -> torch.device:
    """The torch device ``text`` names; ``auto``: CUDA where available, else the CPU."""
    if text == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(text)
