"""Test-wide settings: offline dashboards, few threads, a headless matplotlib."""

import os

os.environ.setdefault("WANDB_MODE", "offline")
os.environ.setdefault("WANDB_SILENT", "true")
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("HYDRA_FULL_ERROR", "1")

import torch  # noqa: E402

torch.set_num_threads(min(2, os.cpu_count() or 1))


import pytest  # noqa: E402


@pytest.fixture(scope="module")
def small_jacquard_root(tmp_path_factory):
    """Ten 96 px scenes in Jacquard's layout (``datasets_fixtures.make_jacquard``), one set per
    test module."""
    from datasets_fixtures import make_jacquard

    root = tmp_path_factory.mktemp("jacquard")
    make_jacquard(root, count=10, size=96)
    return root
