"""Checks of single configuration values (counts, fractions, rates, choices) that stop a command
before any work with one line: ``<key>: <what was given>, expected <what works>``.

The commands run them on the composed config before Hydra starts the task
(:func:`pegg.cli.common.check_command_line`); ``validate_train_config`` runs the training ones
again for every job of a sweep.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from omegaconf import DictConfig, OmegaConf

from pegg.errors import ConfigError, closest_names

__all__ = [
    "check_choice",
    "check_data_values",
    "check_eval_values",
    "check_number",
    "check_prepare_values",
    "check_seed",
    "check_train_values",
]

SEED_LIMIT = 2**32
"""Seeds run from 0 to ``SEED_LIMIT - 1``: numpy's generators take no other value."""

_MISSING = object()


def _value(cfg: DictConfig, key: str) -> Any:
    """The value at the dotted ``key``; ``_MISSING`` when absent or not resolvable here."""
    try:
        return OmegaConf.select(cfg, key, default=_MISSING, throw_on_resolution_failure=True)
    except Exception:  # an interpolation only Hydra's run resolves (hydra:runtime...)
        return _MISSING


def check_number(
    cfg: DictConfig,
    key: str,
    expected: str,
    *,
    integer: bool = False,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    optional: bool = False,
) -> None:
    """Refuse ``cfg.<key>`` unless it is a finite number (a whole one if ``integer``) within
    ``[low, high]`` (an end excluded when ``low_open`` / ``high_open``; ``None``: no bound);
    ``optional``: ``null`` is fine too. An absent key is not checked."""
    value = _value(cfg, key)
    if value is _MISSING or (optional and value is None):
        return
    kinds = (int,) if integer else (int, float)
    fine = isinstance(value, kinds) and not isinstance(value, bool) and math.isfinite(value)
    if fine and low is not None:
        fine = value > low if low_open else value >= low
    if fine and high is not None:
        fine = value < high if high_open else value <= high
    if not fine:
        raise ConfigError(f"{key}: {value!r}, expected {expected}")


def check_choice(cfg: DictConfig, key: str, choices: Sequence[str], why: str = "") -> str | None:
    """Refuse ``cfg.<key>`` unless it is one of ``choices``; the message names the closest."""
    value = _value(cfg, key)
    if value is _MISSING:
        return None
    if value not in choices:
        raise ConfigError(
            f"{key}: {value!r}, expected {' or '.join(map(str, choices))}{why}"
            f"{closest_names(str(value), choices)}"
        )
    return str(value)


def check_seed(cfg: DictConfig) -> None:
    """``seed``: a whole number numpy's and torch's generators both take."""
    check_number(
        cfg,
        "seed",
        f"a whole number from 0 to {SEED_LIMIT - 1} (2**32 - 1)",
        integer=True,
        low=0,
        high=SEED_LIMIT - 1,
    )


def check_data_values(cfg: DictConfig) -> None:
    """``seed``, ``data.batch_size``, ``data.num_workers``, ``data.train_fraction`` and
    ``data.batches_per_epoch``."""
    check_seed(cfg)
    check_number(
        cfg, "data.batch_size", "a whole number >= 1 (samples a batch)", integer=True, low=1
    )
    check_number(
        cfg, "data.num_workers", "a whole number >= 0 (loader processes)", integer=True, low=0
    )
    check_number(
        cfg,
        "data.train_fraction",
        "a fraction between 0 and 1, both excluded (the part for training, e.g. 0.9)",
        low=0,
        high=1,
        low_open=True,
        high_open=True,
    )
    check_number(
        cfg,
        "data.batches_per_epoch",
        "null or a whole number >= 1",
        integer=True,
        low=1,
        optional=True,
    )


def check_train_values(cfg: DictConfig) -> None:
    """The data values, ``module.lr``, ``module.weight_decay`` and the trainer's epoch and step
    limits."""
    check_data_values(cfg)
    check_number(
        cfg, "module.lr", "a number > 0 (the learning rate, e.g. 1e-3)", low=0, low_open=True
    )
    check_number(cfg, "module.weight_decay", "a number >= 0", low=0)
    limit = "a whole number >= 0, or -1 for no limit"
    check_number(cfg, "trainer.max_epochs", limit, integer=True, low=-1, optional=True)
    check_number(cfg, "trainer.max_steps", limit, integer=True, low=-1, optional=True)


def check_eval_values(cfg: DictConfig) -> None:
    """The data values, ``split`` and ``device`` (``cuda`` only where CUDA is available)."""
    check_data_values(cfg)
    check_choice(cfg, "split", ("test", "val"))
    device = check_choice(cfg, "device", ("auto", "cpu", "cuda"))
    if device == "cuda":
        from pegg.devices import device_problem  # lazily: it loads torch

        if problem := device_problem(device, "device"):
            raise ConfigError(problem)


def check_prepare_values(cfg: DictConfig) -> None:
    """The data values and ``verify`` (true or false)."""
    check_data_values(cfg)
    value = _value(cfg, "verify")
    if value is not _MISSING and not isinstance(value, bool):
        raise ConfigError(f"verify: {value!r}, expected true or false")
