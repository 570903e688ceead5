"""Each convention's number lives in one module: the gripper (``pegg.gripper``), the peak
detection defaults (``pegg.detection``), the valid-depth test and the centre's depth window
(``pegg.camera``), the free share of an object's top (``pegg.executability``) and the device
check (``pegg.devices``). The sources under ``src/pegg`` are read with ``ast``, so a second copy
of a number is found wherever it is written (a default, an assignment, a keyword)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import yaml

from pegg.camera import WINDOW_RADIUS
from pegg.detection import MIN_DISTANCE_PX, THRESHOLD, TOP_K, PeakSettings
from pegg.executability import FREE_FRACTION
from pegg.gripper import Gripper

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "pegg"
SOURCES = sorted(PACKAGE.rglob("*.py"))

#: Names whose literal value belongs to one module, and that module.
OWNED = {
    "min_distance": ("peaks.py", {MIN_DISTANCE_PX}),
    "threshold": ("peaks.py", {THRESHOLD}),
    "k": ("peaks.py", {TOP_K}),
    "top_k": ("peaks.py", {TOP_K}),
    "min_opening_m": ("gripper.py", None),
    "max_opening_m": ("gripper.py", None),
    "margin_m": ("gripper.py", None),
    "jaw_m": ("gripper.py", None),
    "finger_m": ("gripper.py", None),
    "MIN_OPENING_M": ("gripper.py", None),
    "MAX_OPENING_M": ("gripper.py", None),
    "free_fraction": ("executability.py", {FREE_FRACTION}),
    "FREE_FRACTION": ("executability.py", None),
    "window_radius": ("camera.py", {WINDOW_RADIUS}),
    "radius": ("camera.py", {WINDOW_RADIUS}),
}
"""``None``: any number is the gripper's."""


def _number(node: ast.AST | None) -> float | None:
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return node.value
    return None


def _named_values(tree: ast.AST):
    """``(name, value node, line)`` of every default, assignment and keyword argument."""
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            args = node.args
            positional = [*args.posonlyargs, *args.args]
            for arg, default in zip(
                positional[len(positional) - len(args.defaults) :], args.defaults, strict=True
            ):
                yield arg.arg, default, default.lineno
            for arg, default in zip(args.kwonlyargs, args.kw_defaults, strict=True):
                if default is not None:
                    yield arg.arg, default, default.lineno
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            yield node.target.id, node.value, node.lineno
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                if isinstance(target, ast.Name):
                    yield target.id, node.value, node.lineno
        elif isinstance(node, ast.keyword) and node.arg is not None:
            yield node.arg, node.value, node.value.lineno


def _relative(path: Path) -> str:
    return path.relative_to(PACKAGE).as_posix()


def test_each_conventions_number_is_written_in_its_own_module_only():
    found = []
    for path in SOURCES:
        tree = ast.parse(path.read_text(), str(path))
        for name, value, line in _named_values(tree):
            number = _number(value)
            if name not in OWNED or number is None:
                continue
            owner, values = OWNED[name]
            if _relative(path) != owner and (values is None or number in values):
                found.append(f"{_relative(path)}:{line}: {name} = {number} (belongs in {owner})")
    assert not found, "\n".join(found)


def test_the_gripper_stroke_appears_only_in_the_gripper_module():
    stroke = set(Gripper().plausible_openings_m) | {Gripper().full_opening_m}
    found = [
        f"{_relative(path)}:{node.lineno}: {node.value}"
        for path in SOURCES
        if _relative(path) != "gripper.py"
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, ast.Constant) and node.value in stroke - {0.005, 0.09}
    ]
    assert not found, "\n".join(found)  # 0.085 m: the widest plausible opening


def test_the_valid_depth_test_and_the_cuda_check_are_written_once():
    depth_test = re.compile(r"isfinite\((\w+)\)\s*&\s*\(\1\s*>\s*0\)")
    cuda = re.compile(r"cuda\.is_available\(\)")
    found = []
    for path in SOURCES:
        text, name = path.read_text(), _relative(path)
        if name != "camera.py" and depth_test.search(text):
            found.append(f"{name}: writes the valid-depth test (use pegg.camera.valid_depth)")
        uses = [m for m in cuda.finditer(text)]
        pinned = text.count("pin_memory=torch.cuda.is_available()")  # not a device check
        if name != "devices.py" and len(uses) > pinned:
            found.append(f"{name}: checks CUDA itself (use pegg.devices.device_problem)")
    assert not found, "\n".join(found)


def test_the_centre_window_is_built_once():
    """A centre's depth window (offsets ``np.arange(-2, 3)``) is built by
    :func:`pegg.camera.window_pixels` alone."""
    window = re.compile(r"arange\(\s*-\s*2\s*,\s*3\s*\)|\[r - 2 : r \+ 3")
    found = [
        _relative(path)
        for path in SOURCES
        if _relative(path) != "camera.py" and window.search(path.read_text())
    ]
    assert not found, f"build the centre window with pegg.camera.window_pixels: {found}"


def test_the_training_configs_detection_settings_are_the_modules_defaults():
    config = yaml.safe_load((ROOT / "conf" / "train.yaml").read_text())
    assert PeakSettings.from_json(config["module"]["detection"]) == PeakSettings()
    assert PeakSettings() == PeakSettings(MIN_DISTANCE_PX, THRESHOLD, 1)
    assert (MIN_DISTANCE_PX, THRESHOLD, TOP_K) == (20, 0.2, 5)  # docs/protocol.md section 5


def test_the_plausible_openings_derive_from_the_label_range():
    from pegg.inference.metric.jaws import JawCheck
    from pegg.plausibility import MAX_OPENING_M, MIN_OPENING_M

    gripper = Gripper()
    assert (gripper.min_opening_m, gripper.max_opening_m, gripper.margin_m) == (0.01, 0.08, 0.005)
    assert (MIN_OPENING_M, MAX_OPENING_M) == gripper.plausible_openings_m == (0.005, 0.085)
    assert JawCheck().max_opening_m == MAX_OPENING_M and JawCheck().margin_m == gripper.margin_m
    assert gripper.full_opening_m == 0.09
