"""A wheel built from the repository ships the Hydra configs, and its console scripts run from a
plain (non-editable) install in a fresh virtual environment."""

import os
import shutil
import site
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest
from datasets_fixtures import make_jacquard

REPO = Path(__file__).resolve().parents[1]


def _clean_copy(tmp_path: Path) -> Path:
    """The tracked and untracked-but-not-ignored files of the repository, as a clean clone has."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=REPO,
        check=True,
        capture_output=True,
    ).stdout.split(b"\0")
    copy = tmp_path / "clone"
    for name in filter(None, listed):
        source = REPO / os.fsdecode(name)
        if source.is_file() and not source.is_symlink():
            (copy / os.fsdecode(name)).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, copy / os.fsdecode(name))
    return copy


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    tmp_path = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation"]
        + [str(_clean_copy(tmp_path)), "-w", str(tmp_path / "dist")],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (path,) = (tmp_path / "dist").glob("pegg-*.whl")
    return path


def test_the_wheel_ships_every_config_of_conf_as_package_data(wheel):
    shipped = {n for n in zipfile.ZipFile(wheel).namelist() if n.endswith(".yaml")}
    expected = {
        f"pegg/conf/{p.relative_to(REPO / 'conf')}" for p in (REPO / "conf").rglob("*.yaml")
    }
    assert expected and shipped == expected
    assert {"pegg/conf/train.yaml", "pegg/conf/sweep/ablation.yaml"} <= shipped


def test_console_scripts_run_from_a_non_editable_install(wheel, tmp_path):
    """``pip install --no-deps`` into a fresh venv that also sees this environment's packages
    (torch, ...; its own site-packages come first, and this environment's ``.pth`` files, such as
    an editable install of the checkout, are not run), then ``pegg-train --help`` and a two-step
    run from a folder outside the repository."""
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python, bin_dir = env_dir / "bin" / "python", env_dir / "bin"
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    parents = [*site.getsitepackages(), sysconfig.get_paths()["purelib"]]
    (Path(purelib) / "parent_env.pth").write_text("\n".join(dict.fromkeys(parents)) + "\n")
    subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "--no-deps", "--ignore-installed", str(wheel)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PEGG_CONFIG_DIR")}
    env |= {"WANDB_MODE": "offline", "WANDB_SILENT": "true", "OMP_NUM_THREADS": "1"}
    located = subprocess.run(
        [
            str(python),
            "-c",
            "import pegg, pegg.cli.common as c; print(pegg.__file__, c.CONFIG_DIR)",
        ],
        cwd=outside,
        env=env,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    assert str(env_dir) in located[0] and located[1].startswith(str(env_dir))  # not the checkout

    help_text = subprocess.run(
        [str(bin_dir / "pegg-train"), "--help"],
        cwd=outside,
        env=env,
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    ).stdout
    assert "sweep: ablation, baselines, cv, input_size, optuna" in help_text
    assert "model: ggcnn, ggcnn2, grconvnet, pegg" in help_text
    import_help = subprocess.run(
        [str(bin_dir / "pegg-import"), "--help"],
        cwd=outside,
        env=env,
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    ).stdout
    assert import_help.startswith("usage: pegg-import [-h] --out OUT")

    data = tmp_path / "jacquard"
    make_jacquard(data, count=6, size=96)
    run = subprocess.run(
        [
            str(bin_dir / "pegg-train"),
            "data=jacquard",
            f"data.root={data}",
            "data.input_size=64",
            "budget=smoke",
            "logger=csv",
            "trainer.enable_progress_bar=false",
            f"hydra.run.dir={tmp_path / 'run'}",
        ],
        cwd=outside,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert (tmp_path / "run" / "checkpoints" / "best.ckpt").is_file()
    assert '"status": "ok"' in (tmp_path / "run" / "result.json").read_text()
