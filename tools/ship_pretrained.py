"""Ship a trained checkpoint as ``src/pegg/pretrained/<name>.ckpt`` with its sidecar JSON.

    python tools/ship_pretrained.py --run logs/sim/pegg_rgbd --name sim_pegg_rgbd \
        --train-command "python train.py experiment=sim/pegg_rgbd" \
        --data-command "make data-sim" --eval logs/sim/pegg_rgbd_eval/summary.json \
        --eval-command "python eval.py ckpt_path=pretrained:sim_pegg_rgbd data=synthetic_sim"

The checkpoint keeps the weights (fp32) and the ``GraspModule`` hyperparameters only (no
optimizer, scheduler or loop state), so every loader reads it but it cannot resume training.
Run it twice: once before the evaluation (``--eval`` omitted: accuracy ``null``), then with the
evaluation's ``summary.json``; the sidecar's sha256 is the shipped file's. The checkpoint carries
its network card (``pegg_card``, :mod:`pegg.card`), made from the sidecar's config and commands.

    python tools/ship_pretrained.py --add-card sim_pegg_rgbd

writes the card into a shipped checkpoint that lacks one (weights and everything else kept) and
updates the sidecar's size and sha256.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import torch
import yaml

from pegg import atomic
from pegg.card import CARD_KEY, Provenance, config_hash
from pegg.models.shipped import PRETRAINED_DIR
from pegg.provenance import sha256_of
from pegg.scale import SCALE_KEY
from pegg.training.checkpoint import card_from_config, write_torch

KEPT = (
    "pytorch-lightning_version",
    "hparams_name",
    "hyper_parameters",
    "epoch",
    "global_step",
    CARD_KEY,
)


def shipped_card(stripped: dict, sidecar: dict) -> dict:
    """The card (JSON) of a shipped checkpoint's contents from its sidecar: its config's data
    depth and hole rule, its scale, train and data commands, and the config's hash."""
    provenance = Provenance(
        train_command=sidecar["train_command"],
        data_command=sidecar["data_command"],
        config_hash=config_hash(sidecar["config"]),
    )
    scale = stripped.get(SCALE_KEY, sidecar.get(SCALE_KEY))
    card = card_from_config(
        stripped["hyper_parameters"], sidecar["config"], scale, provenance, sidecar["name"]
    )
    return card.to_json()


def add_card(name: str) -> Path:
    """Write the card into shipped checkpoint ``name`` (atomically; nothing else changes) and
    the new size and sha256 into its sidecar."""
    target = PRETRAINED_DIR / f"{name}.ckpt"
    sidecar_path = target.with_suffix(".json")
    sidecar = json.loads(sidecar_path.read_text())
    state = torch.load(target, map_location="cpu", weights_only=True)
    state = {k: v for k, v in state.items() if k != SCALE_KEY}
    state[CARD_KEY] = shipped_card(state, sidecar)
    write_torch(state, target)
    sidecar["bytes"], sidecar["sha256"] = target.stat().st_size, sha256_of(target)
    atomic.write_text(sidecar_path, json.dumps(sidecar, indent=2) + "\n")
    return target


def strip_checkpoint(source: Path, target: Path) -> dict:
    """Write ``source``'s weights (fp32) and hyperparameters to ``target``; return them."""
    checkpoint = torch.load(source, map_location="cpu", weights_only=False)
    stripped = {key: checkpoint[key] for key in KEPT if key in checkpoint}
    stripped["state_dict"] = {
        k: v.float() if v.is_floating_point() else v for k, v in checkpoint["state_dict"].items()
    }
    target.parent.mkdir(parents=True, exist_ok=True)
    torch.save(stripped, target)
    return stripped


def best_score(source: Path) -> float | None:
    """The best ``val/acc`` the run's ModelCheckpoint recorded (``None`` if absent)."""
    checkpoint = torch.load(source, map_location="cpu", weights_only=False)
    for key, state in checkpoint.get("callbacks", {}).items():
        if key.startswith("ModelCheckpoint") and state.get("best_model_score") is not None:
            return float(state["best_model_score"])
    return None


def git_commit() -> str:
    return subprocess.run(
        ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True
    ).stdout.strip()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--add-card", metavar="NAME", help="card a shipped checkpoint, then stop")
    parser.add_argument("--run", type=Path, help="the training run's folder")
    parser.add_argument("--name", help="shipped name (pretrained:<name>)")
    parser.add_argument("--train-command")
    parser.add_argument("--data-command")
    parser.add_argument("--eval", type=Path, help="eval.py's summary.json of the shipped file")
    parser.add_argument("--eval-command", default=None)
    parser.add_argument("--note", default=None, help="anything a user should know")
    parser.add_argument(
        "--sensors",
        default=None,
        metavar="NAME[,NAME...]",
        help="the depth sensor models (pegg.world.sensor) the network was trained on and expects",
    )
    parser.add_argument(
        "--checkpoint",
        default="best.ckpt",
        help="which file of the run's checkpoints/ to ship (default best.ckpt; last.ckpt for a "
        "run stopped early)",
    )
    args = parser.parse_args(argv)
    if args.add_card:
        print(add_card(args.add_card))
        return 0
    missing = [f for f in ("run", "name", "train_command", "data_command") if not getattr(args, f)]
    if missing:
        parser.error(f"--{missing[0].replace('_', '-')} is required")

    source = args.run / "checkpoints" / args.checkpoint
    target = PRETRAINED_DIR / f"{args.name}.ckpt"
    if args.eval is None or not target.exists():
        stripped = strip_checkpoint(source, target)
    else:
        stripped = torch.load(target, map_location="cpu", weights_only=False)
    hp = stripped["hyper_parameters"]
    accuracy = None
    if args.eval is not None:
        summary = json.loads(args.eval.read_text())
        accuracy = {
            "accuracy": summary["accuracy"],
            "correct": summary["correct"],
            "images": summary["images"],
            "split": summary["split"],
            "command": args.eval_command,
        }
        if "lift_rate" in summary:
            accuracy["lift_rate"] = summary["lift_rate"]
    card = {
        "name": args.name,
        "model": hp["model"]["name"],
        "modality": hp["modality"],
        "input_size": hp["input_size"],
        **({SCALE_KEY: stripped[CARD_KEY][SCALE_KEY]} if CARD_KEY in stripped else {}),
        **({"sensors": args.sensors.split(",")} if args.sensors else {}),
        "train_command": args.train_command,
        "data_command": args.data_command,
        "held_out": accuracy,
        "training": {
            "epochs": int(stripped.get("epoch", -1)) + 1,
            "steps": int(stripped.get("global_step", 0)),
            "best_val_acc": best_score(source),
        },
        "config": yaml.safe_load((args.run / "config.yaml").read_text()),
        "note": args.note,
        "git_commit": git_commit(),
        "bytes": target.stat().st_size,
        "sha256": sha256_of(target),
    }
    sidecar = target.with_suffix(".json")
    if CARD_KEY not in stripped:
        stripped[CARD_KEY] = shipped_card(stripped, card)
        write_torch(stripped, target)
        card["bytes"], card["sha256"] = target.stat().st_size, sha256_of(target)
    sidecar.write_text(json.dumps(card, indent=2) + "\n")
    print(f"{target} ({card['bytes'] / 1e6:.1f} MB), {sidecar}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
