"""Every command reports a bad argument the same way: one ``pegg: configuration error:`` line on
stderr naming the argument, exit status 2, no usage block (``docs/troubleshooting.md``). Each
command runs in its own process, as a user starts it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
#: The commands that are not console scripts: ``python -m ...`` and the two thin entry points.
MODULE_COMMANDS = {
    "python -m pegg.sim": "pegg.cli.sim:main",
    "python -m pegg.sim.table": "pegg.cli.sim_table:main",
    "python -m pegg.sweeps": "pegg.cli.sweeps:main",
    "train.py": "pegg.cli.train:main",
    "eval.py": "pegg.cli.eval:main",
}
COMMANDS = {**SCRIPTS, **MODULE_COMMANDS}


def run_command(name: str, *args: str) -> subprocess.CompletedProcess:
    """Run command ``name`` (its entry point, with ``sys.argv[0]`` set to its name)."""
    module, function = COMMANDS[name].split(":")
    code = (
        f"import sys; sys.argv[0] = {name.split()[-1]!r}; "
        f"from {module} import {function}; sys.exit({function}())"
    )
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    src = str(ROOT / "src")
    env["PYTHONPATH"] = os.pathsep.join([src, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return subprocess.run(
        [sys.executable, "-W", "ignore", "-c", code, *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**env, "OMP_NUM_THREADS": "1"},
        timeout=300,
    )


def test_every_console_script_is_covered():
    assert set(SCRIPTS) >= {"pegg-synth", "pegg-transfer", "pegg-import", "pegg-predict"}
    assert "pegg-ckpt" in SCRIPTS


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_an_unknown_option_is_one_line_and_status_2(name):
    result = run_command(name, "--no-such-option")
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("pegg: configuration error: ")
    # argparse names missing required arguments before unknown ones
    assert "--no-such-option" in lines[0] or "arguments are required" in lines[0], lines[0]
    assert "usage:" not in result.stderr + result.stdout


@pytest.mark.parametrize(
    ("name", "args", "words"),
    [
        ("pegg-synth", ["--format", "voc", "--out", "x"], "invalid choice: 'voc'"),
        ("pegg-synth", ["--scenes", "many"], "--scenes: invalid int value: 'many'"),
        ("pegg-transfer", ["--scenes", "x"], "--scenes: invalid int value: 'x'"),
        ("pegg-import", ["a.pt", "--out", "x.ckpt", "--modality", "z"], "invalid choice: 'z'"),
    ],
)
def test_a_bad_value_is_one_line_and_status_2(name, args, words):
    result = run_command(name, *args)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert lines[0].startswith("pegg: configuration error: ") and words in lines[0], lines[0]
