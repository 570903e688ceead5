"""The config root and a fast ``--help`` for the Hydra commands (train, eval, prepare).

Hydra's own ``--help`` composes the config once per option of every config group (a few
hundred compositions for ``train``: seconds, many more on a loaded machine). The help here reads
the config folder's file names instead and imports neither Hydra nor torch; ``--hydra-help``
and ``--cfg job`` still go to Hydra (the composed config, its overrides and flags).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["config_dir", "config_groups", "show_config_help"]

#: Folders of the config root that are Hydra's settings rather than choices of a command.
_NOT_GROUPS = {"hydra"}


def config_dir() -> Path:
    """The Hydra config root: ``$PEGG_CONFIG_DIR`` if set; else the configs an installed wheel
    ships as package data (``pegg/conf/``); else the source checkout's ``conf/``."""
    if override := os.environ.get("PEGG_CONFIG_DIR"):
        return Path(override).resolve()
    installed = Path(__file__).parents[1] / "conf"
    if installed.is_dir():
        return installed.resolve()
    return (Path(__file__).parents[3] / "conf").resolve()


def config_groups(root: Path) -> dict[str, list[str]]:
    """Every config group under ``root`` (``model``, ``experiment/paper``, ...) and its options
    (the ``.yaml`` files' stems), sorted."""
    groups: dict[str, list[str]] = {}
    for path in sorted(root.rglob("*.yaml")):
        group = path.parent.relative_to(root).as_posix()
        if group == "." or group.split("/")[0] in _NOT_GROUPS:
            continue
        groups.setdefault(group, []).append(path.stem)
    return groups


def show_config_help(
    prog: str, config_name: str, doc: str | None, argv: list[str] | None = None
) -> bool:
    """Print the help of the command ``prog`` (its defaults ``config_name.yaml``, its module
    docstring ``doc``) and return ``True`` when the command line is ``--help`` / ``-h`` alone;
    else ``False`` (Hydra runs)."""
    args = sys.argv[1:] if argv is None else argv
    if args not in (["--help"], ["-h"]):
        return False
    root = config_dir()
    lines = [
        f"usage: {prog} [KEY=VALUE ...] [GROUP=OPTION ...] [-m] [--debug]",
        "",
        (doc or "").strip(),
        "",
        f"== Config groups (folders of {root}) ==",
    ]
    lines += [f"  {group}: {', '.join(options)}" for group, options in config_groups(root).items()]
    lines += [
        "",
        f"Defaults: {root / (config_name + '.yaml')}. The composed config: `{prog} --cfg job "
        "[overrides]`; Hydra's flags: `--hydra-help`; `--debug` keeps tracebacks.",
    ]
    print("\n".join(lines))
    return True
