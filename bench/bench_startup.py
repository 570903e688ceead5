"""Start-up cost of every command: the wall time of ``--help`` and of an argument error.

Each command of pyproject's ``[project.scripts]`` (and the ``python -m`` commands of
``pegg.cli``) runs in a fresh interpreter, ``--repeats`` times, as its console script would run
it (``from pegg.cli.<module> import main; main()``, ``sys.argv`` set); the table shows the
median wall time of ``--help`` and of an unknown flag (argparse's error, exit status 2; Hydra
commands are shown ``--help`` only), and the modules that cost most to import
(``python -X importtime``)::

    python bench/bench_startup.py [--repeats 5] [--src src] [--top 3]

``--src`` puts another checkout's ``src/`` first on the path (to compare with it on the same
machine). Nothing is written.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Commands besides the console scripts: ``python -m`` forms whose main lives in ``pegg.cli``.
MODULE_COMMANDS = {
    "python -m pegg.sim": "pegg.cli.sim:main",
    "python -m pegg.sim.table": "pegg.cli.sim_table:main",
    "python -m pegg.sweeps": "pegg.cli.sweeps:main",
}
HYDRA = {"pegg-train", "pegg-eval", "pegg-prepare"}


def console_scripts() -> dict[str, str]:
    """pyproject's ``[project.scripts]`` (read as text: ``tomllib`` needs Python 3.11)."""
    text = (ROOT / "pyproject.toml").read_text()
    section = text.split("[project.scripts]", 1)[1].split("\n[", 1)[0]
    return dict(re.findall(r'^([\w-]+)\s*=\s*"([^"]+)"', section, re.M))


def runner(target: str, name: str, args: list[str]) -> str:
    module, _, function = target.partition(":")
    return (
        f"import sys; sys.argv = [{name!r}, *{args!r}]; from {module} import {function}; "
        f"sys.exit({function}())"
    )


def timed(code: str, env: dict[str, str], repeats: int) -> tuple[float, float, int]:
    """Median wall time and CPU time (user + system, s) of ``python -c code``, and its exit
    status. On a loaded machine the CPU time is the steadier of the two."""
    walls, cpus, status = [], [], 0
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, cwd=ROOT, check=False
        )
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        status = done.returncode
    return statistics.median(walls), statistics.median(cpus), status


def heaviest(target: str, env: dict[str, str], top: int) -> str:
    """The ``top`` top-level packages of the largest cumulative import time."""
    module = target.partition(":")[0]
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", f"import {module}"],
        env=env,
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    cost: dict[str, int] = {}
    for line in done.stderr.splitlines():
        parts = line.split("|")
        if len(parts) != 3 or not parts[1].strip().isdigit():
            continue
        name = parts[2].strip()
        if name.startswith("pegg") or "." in name or name in sys.stdlib_module_names:
            continue  # the third-party packages a command pulls in
        cost[name] = max(cost.get(name, 0), int(parts[1]))
    ranked = sorted(cost.items(), key=lambda kv: -kv[1])[:top]
    return ", ".join(f"{n} {us / 1e6:.2f}s" for n, us in ranked)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--src", type=Path, default=ROOT / "src")
    parser.add_argument("--top", type=int, default=3, help="heaviest imports shown per command")
    args = parser.parse_args()
    env = {**os.environ, "PYTHONPATH": str(args.src.resolve()), "WANDB_MODE": "offline"}
    env.pop("HYDRA_FULL_ERROR", None)
    wall, cpu, _ = timed("pass", env, args.repeats)
    commands = {**console_scripts(), **MODULE_COMMANDS}
    print(f"python alone: {wall:.2f} s wall, {cpu:.2f} s CPU; sources: {args.src}")
    print(f"{'command':<24} {'--help wall/CPU':>16} {'bad flag wall/CPU':>18}  heaviest imports")
    for name, target in commands.items():
        wall, cpu, status = timed(runner(target, name, ["--help"]), env, args.repeats)
        helped = f"{wall:.2f} / {cpu:.2f} s" if status == 0 else f"exit {status}"
        bad = "-"
        if name not in HYDRA:
            wall, cpu, code = timed(runner(target, name, ["--no-such-flag"]), env, args.repeats)
            bad = f"{wall:.2f} / {cpu:.2f} s" if code == 2 else f"exit {code}"
        print(f"{name:<24} {helped:>16} {bad:>18}  {heaviest(target, env, args.top)}")


if __name__ == "__main__":
    main()
