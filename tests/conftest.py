"""Test-wide settings: offline dashboards, few threads, a headless matplotlib."""

import os
import subprocess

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


@pytest.fixture
def tmpfs(tmp_path):
    """A real tmpfs mounted at ``tmp_path/mnt`` (another filesystem than ``tmp_path``)."""
    mount = tmp_path / "mnt"
    mount.mkdir()
    done = subprocess.run(  # we are root in the test machines
        ["mount", "-t", "tmpfs", "-o", "size=16m", "tmpfs", str(mount)],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip() or done.returncode}")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)
