"""The dependency rule: a stage of the package never imports a later one.

base -> data -> models -> metric -> training -> inference -> control -> deployment -> sim ->
cli. Imports are read from the source with ``ast`` (module level and inside functions alike),
so a lazy import that would break the rule at run time breaks it here too.

One exemption, and only one: a ``__main__`` module that is a pure shim (a docstring,
``import sys``, ``from pegg.cli.<command> import main`` and ``sys.exit(main())``, nothing else)
may import its command from ``pegg.cli``, so ``python -m pegg.sim`` runs the command that lives
with every other command. Any other statement in a ``__main__`` module makes it an ordinary module
again, held to the rule.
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
            "pegg.native_stderr",
            "pegg.threads",
            "pegg.provenance",
            "pegg.gripper",
            "pegg.devices",
            "pegg.geometry",
            "pegg.iou",
            "pegg.camera",
            "pegg.encoding",
            "pegg.peaks",
            "pegg.detection",
            "pegg.viz",
            "pegg.world",
            "pegg.labeller",
            "pegg.scale",
            "pegg.inference.errors",  # the input errors and the table plane: facts of a
            "pegg.inference.metric.plane",  # frame the plausibility and executability rules use too
            "pegg.executability",
            "pegg.plausibility",
        ),
    ),
    ("data", ("pegg.data",)),
    ("models", ("pegg.models", "pegg.losses", "pegg.card")),
    ("metric", ("pegg.metrics",)),
    ("training", ("pegg.training", "pegg.sweeps", "pegg.conf")),
    ("inference", ("pegg.inference", "pegg.evaluation", "pegg.transfer", "pegg.sanity")),
    ("control", ("pegg.control", "pegg.handeye")),
    ("deployment", ("pegg.sources", "pegg.outputs", "pegg.streaming", "pegg.ros")),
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


def is_cli_shim(path: Path) -> bool:
    """``path`` is a ``__main__.py`` that only runs one command's ``main`` (module docstring)."""
    if path.name != "__main__.py":
        return False
    body = ast.parse(path.read_text(), str(path)).body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]  # the docstring
    expected = ["import sys", "from pegg.cli.{} import main", "sys.exit(main())"]
    if len(body) != len(expected) or not isinstance(body[1], ast.ImportFrom):
        return False
    command = (body[1].module or "").removeprefix("pegg.cli.")
    return [ast.unparse(node) for node in body] == [
        line.format(command) for line in expected
    ] and command.isidentifier()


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
            if is_cli_shim(path) and imported.startswith("pegg.cli."):
                continue
            other = stage_of(imported)
            if rank is not None and other is not None and other > rank:
                violations.append(f"{importer} ({names[rank]}) imports {imported} ({names[other]})")
    assert not violations, "later stages imported:\n" + "\n".join(violations)


def import_graph() -> dict[str, set[str]]:
    """Each pegg module -> the pegg modules it imports (anywhere in the file, lazily too); a
    package stands for its ``__init__``. A module's own package and the packages above it are
    left out: Python initialises them before the module whatever it imports (``from . import
    sibling`` names the package only to reach the sibling)."""
    known = {module_name(p) for p in sources()}
    graph = {}
    for path in sources():
        name = module_name(path)
        parts = name.split(".")
        own = {".".join(parts[:end]) for end in range(1, len(parts) + 1)}
        graph[name] = (imported_modules(path) & known) - own
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of two or more modules (or a module importing itself) of
    ``graph`` (Tarjan's algorithm, iterative), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, edges = work[-1]
            child = next(edges, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                group = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    group.append(member)
                    if member == node:
                        break
                if len(group) > 1 or node in graph.get(node, ()):
                    groups.append(sorted(group))
    return groups


def test_no_import_cycle_among_pegg_modules_lazy_imports_included():
    cycles = import_cycles(import_graph())
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_finder_finds_a_lazy_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"}}
    assert import_cycles(graph) == [["a", "b", "c"], ["e"]]
    assert import_cycles({"a": {"b"}, "b": set()}) == []


def test_every_main_module_outside_the_cli_is_a_pure_shim_of_a_command():
    shims = [p for p in sources() if p.name == "__main__.py" and "cli" not in p.parts]
    assert shims, "python -m pegg.sim and friends have __main__ modules"
    assert [module_name(p) for p in shims if not is_cli_shim(p)] == []


def test_only_a_pure_shim_is_exempt(tmp_path):
    shim = tmp_path / "__main__.py"
    shim.write_text(
        '"""Doc."""\n\nimport sys\n\nfrom pegg.cli.sim import main\n\nsys.exit(main())\n'
    )
    assert is_cli_shim(shim)
    shim.write_text("import sys\n\nfrom pegg.cli.sim import main\n\nx = 1\nsys.exit(main())\n")
    assert not is_cli_shim(shim)
    shim.write_text("import sys\n\nfrom pegg.cli.sim import main, parse_args\n\nsys.exit(main())\n")
    assert not is_cli_shim(shim)
    (tmp_path / "table.py").write_text(shim.read_text().replace(", parse_args", ""))
    assert not is_cli_shim(tmp_path / "table.py")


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
