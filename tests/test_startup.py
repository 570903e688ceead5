"""Start-up: a command's ``--help`` and argument errors load no more than they need.

Each check runs in a fresh interpreter and looks at ``sys.modules`` after the command has
printed its help or refused a flag (no wall-clock asserts: ``bench/bench_startup.py`` times
them)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"


def run_python(code: str) -> subprocess.CompletedProcess[str]:
    """``code`` in a fresh interpreter with this checkout's ``src`` first on the path."""
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )


def modules_after(module: str, args: list[str]) -> tuple[int, set[str]]:
    """The exit status of ``module``'s ``main`` on ``args`` (raised or returned) and the
    top-level packages then imported."""
    code = (
        "import sys\n"
        f"sys.argv = ['x', *{args!r}]\n"
        f"from {module} import main\n"
        "try:\n    status = main() or 0\nexcept SystemExit as end:\n    status = end.code\n"
        "print(status)\nprint(' '.join(sorted({m.split('.')[0] for m in sys.modules})))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    env.pop("HYDRA_FULL_ERROR", None)
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    status, loaded = done.stdout.strip().splitlines()[-2:]
    return int(status), set(loaded.split())


@pytest.mark.parametrize("command", ["predict", "export", "calibrate"])
@pytest.mark.parametrize("args", [["--help"], ["--no-such-flag"]])
def test_help_and_argument_errors_load_neither_torch_nor_opencv(command, args):
    status, loaded = modules_after(f"pegg.cli.{command}", args)
    assert status == (0 if args == ["--help"] else 2)
    assert not loaded & {"torch", "cv2", "lightning", "onnxruntime", "openvino", "numpy"}


@pytest.mark.parametrize("command", ["import_weights", "synth", "transfer", "sim", "sim_table"])
@pytest.mark.parametrize("args", [["--help"], ["--no-such-flag"]])
def test_help_and_argument_errors_load_neither_torch_nor_pybullet(command, args):
    status, loaded = modules_after(f"pegg.cli.{command}", args)
    assert status == (0 if args == ["--help"] else 2)
    assert not loaded & {"torch", "cv2", "pybullet", "lightning", "numpy", "scipy"}


@pytest.mark.parametrize("args", [["--help"], ["--no-such-flag"]])
def test_the_sweeps_commands_help_loads_neither_hydra_nor_matplotlib(args):
    status, loaded = modules_after("pegg.cli.sweeps", args)
    assert status == (0 if args == ["--help"] else 2)
    assert not loaded & {"torch", "hydra", "matplotlib", "omegaconf", "numpy"}


def test_the_light_option_lists_are_those_of_the_modules_that_use_them():
    from pegg.data.synthetic.generator import PRESETS
    from pegg.data.synthetic.options import PRESET_NAMES
    from pegg.models.names import NETWORK_MODULES, RELEASED_NETWORKS
    from pegg.models.registry import available_models
    from pegg.models.released import RELEASED_MODELS
    from pegg.world.options import SENSOR_NAMES, TABLE_STYLES
    from pegg.world.sensor import SENSORS
    from pegg.world.textures import STYLED_TABLES

    assert tuple(PRESETS) == PRESET_NAMES
    assert PRESETS["cornell"]["fmt"] == "cornell"
    assert PRESETS["transfer_objects"]["object_set"] == "random"
    assert tuple(RELEASED_MODELS) == RELEASED_NETWORKS
    assert RELEASED_MODELS["pegg"].title != RELEASED_MODELS["ggcnn2"].title
    assert available_models() == sorted(NETWORK_MODULES)
    assert tuple(SENSORS) == SENSOR_NAMES
    assert TABLE_STYLES[-len(STYLED_TABLES) :] == tuple(STYLED_TABLES)


def test_the_registry_registers_the_networks_when_first_asked():
    code = (
        "import sys\nfrom pegg.models.registry import get_model_class\n"
        "assert 'pegg.models.ggcnn2' not in sys.modules\n"
        "print(get_model_class('ggcnn2').__name__)\n"
    )
    done = run_python(code)
    assert done.stdout.strip() == "GGCNN2"


@pytest.mark.parametrize("command", ["train", "eval", "prepare"])
def test_the_hydra_commands_help_loads_neither_hydra_nor_torch(command):
    status, loaded = modules_after(f"pegg.cli.{command}", ["--help"])
    assert status == 0
    assert not loaded & {"torch", "lightning", "hydra", "omegaconf", "numpy"}


def test_the_hydra_commands_help_lists_every_config_group_and_its_options(tmp_path):
    from pegg.cli.config_help import config_groups, show_config_help

    root = tmp_path / "conf"
    for name in ("train.yaml", "model/pegg.yaml", "model/ggcnn.yaml", "experiment/sim/base.yaml"):
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text("{}\n")
    (root / "hydra" / "launcher").mkdir(parents=True)
    (root / "hydra" / "launcher" / "joblib.yaml").write_text("{}\n")
    assert config_groups(root) == {"experiment/sim": ["base"], "model": ["ggcnn", "pegg"]}
    shipped = config_groups(Path(__file__).resolve().parents[1] / "conf")
    assert shipped["model"] == ["ggcnn", "ggcnn2", "grconvnet", "pegg"]
    assert {"activation", "downsampling", "loss", "modality", "sweep"} <= set(shipped)
    assert not show_config_help("python train.py", "train", "doc", ["--help", "model=pegg"])


def test_package_names_load_on_first_use():
    code = (
        "import sys\nimport pegg.inference, pegg.control, pegg.data, pegg.models, pegg.world\n"
        "import pegg.sim, pegg.sim.table, pegg.transfer, pegg.data.synthetic\n"
        "assert not {'torch', 'numpy', 'pybullet'} & set(sys.modules)\n"
        "from pegg.inference import BACKENDS, GraspPredictor\n"
        "assert 'torch' in sys.modules and GraspPredictor.__name__ == 'GraspPredictor'\n"
        "assert pegg.inference.__dict__['GraspPredictor'] is GraspPredictor\n"
        "try:\n    pegg.inference.NoSuchName\nexcept AttributeError as e:\n    print(e)\n"
    )
    done = run_python(code)
    assert "module 'pegg.inference' has no attribute 'NoSuchName'" in done.stdout
