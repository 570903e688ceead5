"""Evaluation of a checkpoint: accuracy, per-image results (CSV) and pictures of grasps."""

from __future__ import annotations

import csv
import heapq
import json
import logging
import math
from typing import Any

import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, open_dict
from tqdm import tqdm

from pegg.encoding import postprocess
from pegg.training.checks import (
    check_checkpoint,
    check_checkpoint_matches,
    check_data_root,
    check_input_size,
    check_modality,
    input_multiple,
)
from pegg.training.pictures import prediction_figure
from pegg.training.run import load_module, output_dir
from pegg.viz import save_png

log = logging.getLogger(__name__)

CSV_FIELDS = [
    "index",
    "correct",
    "iou",
    "angle_error_deg",
    "row",
    "col",
    "angle_deg",
    "length_px",
    "jaw_px",
    "quality",
    "num_gt",
]


def _fill_from_checkpoint(cfg: DictConfig, hparams: Any) -> None:
    """``data.modality`` / ``data.input_size`` left unset take the checkpoint's values."""
    with open_dict(cfg):
        if cfg.data.get("modality") is None:
            cfg.data.modality = hparams.modality
        if cfg.data.get("input_size") is None:
            cfg.data.input_size = hparams.input_size


def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def _loader(datamodule, split: str):
    datamodule.prepare_data()
    datamodule.setup("test" if split == "test" else "validate")
    if split == "test":
        return datamodule.test_dataloader()
    if split == "val":
        return datamodule.val_dataloader()
    raise ValueError(f"split={split!r}: expected 'test' or 'val'")


def evaluate(cfg: DictConfig) -> dict[str, Any]:
    """Score ``cfg.ckpt_path`` on ``cfg.data``'s ``cfg.split``; writes ``results.csv``,
    ``summary.json`` and ``pictures.png`` into the run's output folder and returns the summary."""
    ckpt = check_checkpoint(cfg.ckpt_path)
    module = load_module(ckpt)
    hp = module.hparams
    _fill_from_checkpoint(cfg, hp)
    modality = check_modality(cfg.data.modality)
    check_checkpoint_matches(hp, modality)
    check_input_size(cfg.data.input_size, hp.model["name"], input_multiple(hp.model["name"]))
    check_data_root(cfg.data)

    datamodule = instantiate(cfg.data, _convert_="all")
    loader = _loader(datamodule, str(cfg.split))
    metric = module.make_metric()
    device = _device(str(cfg.get("device", "auto")))
    module.to(device).eval()
    out = output_dir(cfg)
    out.mkdir(parents=True, exist_ok=True)

    rows: list[dict[str, Any]] = []
    best: list[tuple[float, int, dict]] = []  # min-heap of the most confident images
    with torch.inference_mode():
        for batch in tqdm(loader, desc=f"evaluating {cfg.split}", unit="batch"):
            x = batch["x"].to(device)
            quality, angle, opening = postprocess(*(p.float() for p in module(x)))
            rects = [r.to(device) for r in batch["rects"]]
            scores = metric.score(quality, angle, opening, rects)
            for i, index in enumerate(batch["index"].tolist()):
                grasp = scores.grasp[i].tolist()
                conf = scores.grasps[i].quality
                top = float(conf[0]) if conf is not None and len(conf) else float("nan")
                rows.append(
                    {
                        "index": index,
                        "correct": bool(scores.correct[i]),
                        "iou": float(scores.iou[i]),
                        "angle_error_deg": float(scores.angle_error[i]),
                        "row": grasp[0],
                        "col": grasp[1],
                        "angle_deg": math.degrees(grasp[2])
                        if not math.isnan(grasp[2])
                        else math.nan,
                        "length_px": grasp[3],
                        "jaw_px": grasp[4],
                        "quality": top,
                        "num_gt": int(batch["rects"][i].shape[0]),
                    }
                )
                key = -1.0 if math.isnan(top) else top
                item = (
                    key,
                    index,
                    {
                        "x": batch["x"][i],
                        "quality": quality[i],
                        "angle": angle[i],
                        "opening": opening[i],
                        "grasps": scores.grasps[i],
                        "rects": batch["rects"][i],
                        "correct": bool(scores.correct[i]),
                    },
                )
                if len(best) < int(cfg.num_pictures):
                    heapq.heappush(best, item)
                elif best and key > best[0][0]:
                    heapq.heapreplace(best, item)

    correct = sum(r["correct"] for r in rows)
    accuracy = correct / len(rows) if rows else float("nan")
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    pictures = None
    if best:
        figures = [
            prediction_figure(
                b["x"],
                modality,
                b["quality"],
                b["angle"],
                b["opening"],
                b["grasps"],
                b["rects"],
                title=f"image {index}: quality {key:.2f}, {'correct' if b['correct'] else 'wrong'}",
            )
            for key, index, b in sorted(best, reverse=True)
        ]
        pictures = out / "pictures.png"
        save_png(np.concatenate(figures, axis=0), pictures)
    summary = {
        "checkpoint": str(ckpt),
        "model": hp.model["name"],
        "modality": modality,
        "input_size": int(cfg.data.input_size),
        "split": str(cfg.split),
        "images": len(rows),
        "correct": int(correct),
        "accuracy": accuracy,
        "results_csv": str(out / "results.csv"),
        "pictures": str(pictures) if pictures else None,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
