"""The dependency rule: a stage of the package never imports a later one.

base -> data -> models -> metric -> training -> inference -> control -> sim -> cli. Imports are
read from the source with ``ast`` (module level and inside functions alike), so a lazy import
that would break the rule at run time breaks it here too.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "pegg"

#: Each stage, earliest first, and the modules (or packages) in it.
STAGES: list[tuple[str, tuple[str, ...]]] = [
    (
        "base",
        (
            "pegg",
            "pegg.errors",
            "pegg.atomic",
            "pegg.geometry",
            "pegg.iou",
            "pegg.camera",
            "pegg.encoding",
            "pegg.detection",
            "pegg.viz",
            "pegg.world",
            "pegg.labeller",
        ),
    ),
    ("data", ("pegg.data",)),
    ("models", ("pegg.models", "pegg.losses")),
    ("metric", ("pegg.metrics",)),
    ("training", ("pegg.training", "pegg.sweeps", "pegg.conf")),
    ("inference", ("pegg.inference", "pegg.evaluation")),
    ("control", ("pegg.control",)),
    ("sim", ("pegg.sim",)),
    ("cli", ("pegg.cli",)),
]
RANK = {name: rank for rank, (_, names) in enumerate(STAGES) for name in names}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def stage_of(module: str) -> int | None:
    """Rank of the longest entry of :data:`STAGES` that is ``module`` or a package above it."""
    parts = module.split(".")
    for end in range(len(parts), 0, -1):
        if (prefix := ".".join(parts[:end])) in RANK:
            return RANK[prefix]
    return None


def imported_modules(path: Path) -> set[str]:
    """Every ``pegg`` module ``path`` imports, anywhere in the file (relative imports resolved)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            found.add(base)
            # ``from pegg import geometry`` imports the module pegg.geometry
            found |= {f"{base}.{alias.name}" for alias in node.names if _is_module(base, alias)}
    return {m for m in found if m == "pegg" or m.startswith("pegg.")}


def _is_module(base: str, alias: ast.alias) -> bool:
    target = PACKAGE.parent.joinpath(*base.split("."), alias.name)
    return target.with_suffix(".py").is_file() or (target / "__init__.py").is_file()


def sources() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def test_every_module_belongs_to_a_stage():
    unplaced = [module_name(p) for p in sources() if stage_of(module_name(p)) is None]
    assert not unplaced, f"add these modules to a stage of STAGES: {unplaced}"


def test_no_module_imports_a_later_stage():
    names = [stage for stage, _ in STAGES]
    violations = []
    for path in sources():
        importer = module_name(path)
        rank = stage_of(importer)
        for imported in sorted(imported_modules(path)):
            other = stage_of(imported)
            if rank is not None and other is not None and other > rank:
                violations.append(f"{importer} ({names[rank]}) imports {imported} ({names[other]})")
    assert not violations, "later stages imported:\n" + "\n".join(violations)


def test_training_writes_results_without_the_sweeps_and_evaluation_uses_no_run_internals():
    imports = {module_name(p): imported_modules(p) for p in sources()}
    assert not {m for m in imports["pegg.training.run"] if m.startswith("pegg.sweeps")}
    assert "pegg.training.run" not in imports["pegg.evaluation"]
    assert "pegg.training.results" in imports["pegg.training.run"]
    assert "pegg.training.results" in imports["pegg.sweeps.collect"]


def test_the_import_reader_sees_lazy_and_relative_imports(tmp_path, monkeypatch):
    package = tmp_path / "pegg"
    (package / "sub").mkdir(parents=True)
    (package / "geometry.py").write_text("")
    (package / "sub" / "__init__.py").write_text("")
    module = package / "sub" / "mod.py"
    module.write_text(
        "import numpy\nfrom .. import geometry\n\ndef f():\n    from pegg.sim import robot\n"
    )
    monkeypatch.setattr(f"{__name__}.PACKAGE", package)
    assert imported_modules(module) == {"pegg", "pegg.geometry", "pegg.sim"}
