"""Ship a trained checkpoint as ``src/pegg/pretrained/<name>.ckpt`` with its sidecar JSON.

    python tools/ship_pretrained.py --run logs/sim/pegg_rgbd --name sim_pegg_rgbd \
        --train-command "python train.py experiment=sim/pegg_rgbd" \
        --data-command "make data-sim" --eval logs/sim/pegg_rgbd_eval/summary.json \
        --eval-command "python eval.py ckpt_path=pretrained:sim_pegg_rgbd data=synthetic_sim"

The checkpoint keeps the weights (fp32) and the ``GraspModule`` hyperparameters only (no
optimizer, scheduler or loop state), so every loader reads it but it cannot resume training.
Run it twice: once before the evaluation (``--eval`` omitted: accuracy ``null``), then with the
evaluation's ``summary.json``; the sidecar's sha256 is the shipped file's.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import torch
import yaml

from pegg.models.shipped import PRETRAINED_DIR
from pegg.provenance import sha256_of
from pegg.scale import SCALE_KEY

KEPT = (
    "pytorch-lightning_version",
    "hparams_name",
    "hyper_parameters",
    "epoch",
    "global_step",
    SCALE_KEY,
)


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
    parser.add_argument("--run", type=Path, required=True, help="the training run's folder")
    parser.add_argument("--name", required=True, help="shipped name (pretrained:<name>)")
    parser.add_argument("--train-command", required=True)
    parser.add_argument("--data-command", required=True)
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
        **({SCALE_KEY: stripped[SCALE_KEY]} if SCALE_KEY in stripped else {}),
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
    sidecar.write_text(json.dumps(card, indent=2) + "\n")
    print(f"{target} ({card['bytes'] / 1e6:.1f} MB), {sidecar}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
