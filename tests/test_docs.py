"""The README and docs/*.md show only what exists: links, make targets, commands, their flags and
the Hydra overrides they pass.

Commands are read from fenced code blocks (one a line, ``\\`` continues it, ``#`` starts a comment)
and from inline code spans. A command is ``make``, a console script of pyproject's
``[project.scripts]``, ``python train.py`` / ``python eval.py`` (or ``train.py ...`` in prose),
``python -m <module>`` or ``python bench|tools/<script>.py``. Flags are checked against the parser
the command really builds (``ArgumentParser.parse_args`` is intercepted, so nothing runs); Hydra
overrides are composed with the real configs. A span that is a lone override
(``data.input_size=480``) must compose with ``train.yaml``, ``eval.yaml`` or ``prepare.yaml``
when its first key is a config group or a top-level key of those. Flags listed under a heading
``Options of `<command>``` belong to that command.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import io
import re
import runpy
import shlex
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig

from pegg.cli.common import CONFIG_DIR

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: Hydra commands and the config each composes.
HYDRA_CONFIGS = {
    "train.py": "train",
    "eval.py": "eval",
    "pegg-train": "train",
    "pegg-eval": "eval",
    "pegg-prepare": "prepare",
}
#: Flags every Hydra command takes (Hydra's own and pegg's ``--debug``).
HYDRA_FLAGS = {"-m", "--multirun", "--debug", "--help", "--cfg", "--info", "--resolve"}
REPO_DIRS = ("conf", "src", "tests", "bench", "tools", "docs")
FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.M | re.S)
SPAN = re.compile(r"(?<!`)`([^`]+)`(?!`)")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
HEADING = re.compile(r"^(#+)\s+(.*)$", re.M)
OPTIONS_HEADING = re.compile(r"^#+ Options of `([^`]+)`", re.M)
FLAG = re.compile(r"^\[?(--?[a-zA-Z][\w-]*)")
OVERRIDE = re.compile(r"^[+~]{0,2}[a-zA-Z_][\w.@/-]*=")


@dataclass(frozen=True)
class Shown:
    """A command line as a page shows it."""

    page: str
    text: str

    def __str__(self) -> str:
        return f"{self.page}: {self.text!r}"


@cache
def scripts() -> dict[str, str]:
    """pyproject's ``[project.scripts]`` (read as text: ``tomllib`` needs Python 3.11)."""
    text = (ROOT / "pyproject.toml").read_text()
    section = text.split("[project.scripts]", 1)[1].split("\n[", 1)[0]
    return dict(re.findall(r'^([\w-]+)\s*=\s*"([^"]+)"', section, re.M))


def make_targets() -> set[str]:
    return set(re.findall(r"^([\w.-]+)\s*:(?!=)", (ROOT / "Makefile").read_text(), re.M))


def fenced_lines(text: str) -> Iterator[str]:
    for block in FENCE.findall(text):
        for line in block.replace("\\\n", " ").splitlines():
            line = re.sub(r"(^|\s)#.*$", "", line).strip()
            if line:
                yield line


def spans(text: str) -> Iterator[str]:
    for span in SPAN.findall(FENCE.sub("", text)):
        yield " ".join(span.split())


def shown(pages: list[Path] = PAGES) -> list[Shown]:
    found = []
    for page in pages:
        text = page.read_text()
        name = page.relative_to(ROOT).as_posix() if page.is_relative_to(ROOT) else page.name
        found += [Shown(name, line) for line in [*fenced_lines(text), *spans(text)]]
    return found


def tokens(text: str) -> list[str]:
    try:
        return shlex.split(text)
    except ValueError:  # an unbalanced quote in prose
        return text.split()


def command_of(words: list[str]) -> tuple[str, list[str]] | None:
    """``(command, arguments)`` for a line that runs a pegg command, else None."""
    if not words:
        return None
    if words[0] == "make":
        return "make", words[1:]
    if words[0] in scripts() or words[0] in ("train.py", "eval.py"):
        return words[0], words[1:]
    if words[0] == "python" and len(words) > 1:
        if words[1] == "-m" and len(words) > 2:
            return f"python -m {words[2]}", words[3:]
        if words[1].endswith(".py"):
            return words[1], words[2:]
    return None


def commands(items: list[Shown]) -> list[tuple[Shown, str, list[str]]]:
    found = []
    for item in items:
        parsed = command_of(tokens(item.text))
        if parsed:
            found.append((item, *parsed))
    return found


def flags(arguments: list[str]) -> set[str]:
    found = set()
    for word in arguments:
        for part in word.split("|"):
            match = FLAG.match(part)
            if match and match.group(1) != "--":
                found.add(match.group(1).split("=")[0])
    return found


# -- what the commands accept ------------------------------------------------------------------


class _Parsed(BaseException):
    """Raised instead of parsing: carries the parser a command built (nothing else runs)."""

    def __init__(self, parser: argparse.ArgumentParser) -> None:
        self.parser = parser


def _capture(self: argparse.ArgumentParser, *args: object, **kwargs: object) -> None:
    raise _Parsed(self)


@cache
def accepted_flags(command: str) -> frozenset[str]:
    """The option strings of the parser ``command`` builds when it starts."""
    if command.startswith("python -m "):
        module = command.removeprefix("python -m ")
        start = lambda: runpy.run_module(module, run_name="__main__", alter_sys=True)  # noqa: E731
    elif command.endswith(".py"):
        path = ROOT / command
        start = lambda: runpy.run_path(str(path), run_name="__main__")  # noqa: E731
    else:
        module, _, function = scripts()[command].partition(":")
        start = getattr(importlib.import_module(module), function)
    saved_argv, saved_path = sys.argv, list(sys.path)
    sys.argv, sys.path = [command], [str((ROOT / command).parent), *sys.path]
    originals = argparse.ArgumentParser.parse_args, argparse.ArgumentParser.parse_known_args
    argparse.ArgumentParser.parse_args = argparse.ArgumentParser.parse_known_args = _capture
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            start()
    except _Parsed as parsed:
        return frozenset(parsed.parser._option_string_actions)
    finally:
        argparse.ArgumentParser.parse_args, argparse.ArgumentParser.parse_known_args = originals
        sys.argv, sys.path = saved_argv, saved_path
    raise AssertionError(f"{command} did not build an argparse parser")


def runnable(command: str) -> bool:
    if command.startswith("python -m "):
        module = command.removeprefix("python -m ")
        spec = importlib.util.find_spec(module)
        return spec is not None and (
            spec.submodule_search_locations is None
            or importlib.util.find_spec(f"{module}.__main__") is not None
        )
    if command.endswith(".py"):
        return (ROOT / command).is_file()
    return command in scripts()


# -- Hydra overrides ---------------------------------------------------------------------------


def is_group(key: str) -> bool:
    return (Path(CONFIG_DIR) / key).is_dir()


def concrete(override: str) -> list[str] | None:
    """The override as one or more composable overrides (a sweep gives one per value); None for
    a placeholder option of a group (``experiment=paper/<row>``)."""
    key, _, value = override.partition("=")
    if "|" in value:  # prose lists the choices: each must be one
        return [c for v in value.split("|") for c in concrete(f"{key}={v}") or []] or None
    if "<" in value or "..." in value or not value:
        if is_group(key.lstrip("+~")):
            return None
        value = "placeholder"
    parsed = OverridesParser.create().parse_override(f"{key}={value}")
    if parsed.is_sweep_override():
        return [f"{key}={v}" for v in parsed.sweep_string_iterator()]
    return [f"{key}={value}"]


def selects_group(override: str) -> bool:
    key = override.partition("=")[0].lstrip("+~")
    return "/" in key or is_group(key)


def compose_error(config: str, overrides: list[str]) -> str | None:
    try:
        compose(config, overrides=overrides, return_hydra_config=True)
    except Exception as error:  # noqa: BLE001 - any failure to compose is the finding
        return f"{type(error).__name__}: {str(error).splitlines()[0]}"
    return None


@pytest.fixture(scope="module")
def hydra_root():
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        yield


def has_key(cfg: DictConfig, dotted: str) -> bool:
    node = cfg
    for part in dotted.split("."):
        if not isinstance(node, DictConfig) or part not in node:
            return False
        node = node._get_node(part)
    return True


@cache
def lone_override_configs() -> tuple[DictConfig, ...]:
    """The configs a lone override may belong to: train (with each data option), eval, prepare."""
    data = sorted(p.stem for p in (Path(CONFIG_DIR) / "data").glob("*.yaml"))
    configs = [compose("train", [f"data={d}"], return_hydra_config=True) for d in data]
    return (*configs, *(compose(c, [], return_hydra_config=True) for c in ("eval", "prepare")))


# -- the tests ---------------------------------------------------------------------------------


def relative_links(page: Path) -> Iterator[str]:
    for target in LINK.findall(FENCE.sub("", page.read_text())):
        if not re.match(r"^[a-z]+:", target):
            yield target


def slug(heading: str) -> str:
    """GitHub's anchor for a heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def link_problems(pages: list[Path] = PAGES) -> list[str]:
    problems = []
    for page in pages:
        for target in relative_links(page):
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.exists():
                problems.append(f"{page.name}: {target} does not exist")
            elif anchor and file.suffix == ".md":
                anchors = {slug(h) for _, h in HEADING.findall(file.read_text())}
                if anchor not in anchors:
                    problems.append(f"{page.name}: {target}: no heading #{anchor}")
    return problems


def path_problems(items: list[Shown]) -> list[str]:
    paths = re.compile(rf"^(?:{'|'.join(REPO_DIRS)})/[\w./-]*$")
    return [
        f"{item}: no such file or folder"
        for item in items
        if paths.match(item.text) and "<" not in item.text and not (ROOT / item.text).exists()
    ]


def command_problems(items: list[Shown]) -> list[str]:
    problems = []
    targets = make_targets()
    for item, command, arguments in commands(items):
        if command == "make":
            missing = [w for w in arguments if "=" not in w and not w.startswith("-")]
            problems += [f"{item}: no make target {w!r}" for w in missing if w not in targets]
        elif command in HYDRA_CONFIGS:
            unknown = flags(arguments) - HYDRA_FLAGS
            problems += [f"{item}: {command} takes no flag {f}" for f in sorted(unknown)]
        elif not runnable(command):
            problems.append(f"{item}: {command} is not a console script or runnable module")
        else:
            unknown = flags(arguments) - accepted_flags(command)
            problems += [f"{item}: {command} takes no flag {f}" for f in sorted(unknown)]
    return problems


def options_problems(pages: list[Path] = PAGES) -> list[str]:
    """Flags in spans under ``Options of `<command>``` headings, against that command."""
    problems = []
    for page in pages:
        text = page.read_text()
        for match in OPTIONS_HEADING.finditer(text):
            command, _ = command_of(tokens(match.group(1))) or (match.group(1), [])
            end = HEADING.search(text, match.end())
            section = text[match.end() : end.start() if end else len(text)]
            shown_flags = set().union(*(flags(tokens(s)) for s in spans(section)))
            unknown = shown_flags - accepted_flags(command)
            problems += [f"{page.name}: {command} takes no flag {f}" for f in sorted(unknown)]
    return problems


def override_problems(items: list[Shown]) -> list[str]:
    """Command lines are composed in buckets of the same config and group choices (one compose
    per bucket, every plain override of its lines at once; line by line only when it fails)."""
    problems = []
    buckets: dict[tuple[str, tuple[str, ...]], list[tuple[Shown, list[str]]]] = {}
    for item, command, arguments in commands(items):
        if command not in HYDRA_CONFIGS:
            continue
        options = [c for w in arguments if OVERRIDE.match(w) and (c := concrete(w))]
        groups = [values for values in options if selects_group(values[0])]
        plain = [values[0] for values in options if not selects_group(values[0])]
        first = [values[0] for values in groups]
        choices = [first] + [
            first[:i] + [value] + first[i + 1 :]
            for i, values in enumerate(groups)
            for value in values[1:]
        ]
        for choice in choices:
            bucket = buckets.setdefault((HYDRA_CONFIGS[command], tuple(choice)), [])
            bucket.append((item, plain))
    for (config, groups), lines in buckets.items():
        merged = list({o.partition("=")[0]: o for _, plain in lines for o in plain}.values())
        if compose_error(config, [*groups, *merged]) is None:
            continue
        for item, plain in lines:
            if error := compose_error(config, [*groups, *plain]):
                problems.append(f"{item}: {error}")
    configs = lone_override_configs()
    known = set().union(*(cfg.keys() for cfg in configs)) | {"hydra"}
    known |= {p.name for p in Path(CONFIG_DIR).iterdir() if p.is_dir()}
    for item in items:
        text = item.text
        if not OVERRIDE.match(text) or " " in text:
            continue
        if re.split(r"[./=]", text.lstrip("+~"))[0] not in known or not concrete(text):
            continue
        key = text.partition("=")[0]
        if selects_group(text):
            for option in concrete(text) or []:
                group, _, name = option.lstrip("+~").partition("=")
                if name != "null" and not (Path(CONFIG_DIR) / group / f"{name}.yaml").is_file():
                    problems.append(f"{item}: no option {name!r} in conf/{group}/")
        elif not key.startswith("+") and not any(has_key(c, key.lstrip("~")) for c in configs):
            problems.append(f"{item}: no key {key.lstrip('~')!r} in train, eval or prepare")
    return problems


def test_every_relative_link_and_path_shown_exists():
    assert link_problems() + path_problems(shown()) == []


def test_every_command_shown_exists_and_takes_the_flags_shown():
    assert command_problems(shown()) + options_problems() == []


def test_every_hydra_override_shown_composes_with_the_real_configs(hydra_root):
    assert override_problems(shown()) == []


def test_a_wrong_flag_target_link_or_override_is_found(hydra_root, tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "See [the protocol](protocol.md) and ![a picture](images/nope.png).\n"
        "```bash\nmake demoo\npegg-export best.ckpt --format onnx --no-such-flag\n"
        "python train.py model=pegg data.input_sise=480\npython -m pegg.nope\n```\n"
        "`python -m pegg.sim --scenario static --trials 10 --nope`, `budget=nope`\n"
    )
    items = shown([page])
    assert link_problems([page]) == [
        "page.md: protocol.md does not exist",
        "page.md: images/nope.png does not exist",
    ]
    problems = command_problems(items)
    assert any("no make target 'demoo'" in p for p in problems)
    assert any("pegg-export takes no flag --no-such-flag" in p for p in problems)
    assert any("python -m pegg.sim takes no flag --nope" in p for p in problems)
    assert any("python -m pegg.nope is not a console script" in p for p in problems)
    assert not any("no flag --format" in p or "no flag --trials" in p for p in problems)
    overrides = override_problems(items)
    assert len(overrides) == 2
    assert "input_sise" in overrides[0] and "budget=nope" in overrides[1]
