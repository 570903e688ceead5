"""Evaluation of a checkpoint: accuracy, per-image results (CSV) and pictures of grasps.

The network runs in a :class:`pegg.inference.GraspPredictor`, so ``backend=`` (``torch``,
``onnxruntime``, ``openvino``) and ``precision=`` (``fp32``, ``bf16``) score exactly what a
deployment runs.
"""

from __future__ import annotations

import csv
import heapq
import json
import logging
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, open_dict
from tqdm import tqdm

from pegg.data.dataset import GraspDataset
from pegg.data.jacquard import format_jacquard_grasps, labelled_image_side
from pegg.detection import detect_grasps
from pegg.encoding import postprocess
from pegg.geometry import Grasps, rectangles_to_grasps
from pegg.inference import GraspPredictor, InputError
from pegg.inference.network import training_depth
from pegg.training.checkpoint import load_module
from pegg.training.checks import (
    ConfigError,
    check_checkpoint,
    check_checkpoint_matches,
    check_data_root,
    check_input_size,
    check_modality,
    input_multiple,
)
from pegg.training.pictures import prediction_figure
from pegg.training.results import output_dir
from pegg.viz import save_png

log = logging.getLogger(__name__)

#: The lineage's Jacquard simulated-grasp-trial submission, written with ``jacquard_output=true``.
JACQUARD_OUTPUT = "jacquard_output.txt"

CSV_FIELDS = [
    "index",
    "image",
    "correct",
    "iou",
    "angle_error_deg",
    "row",
    "col",
    "angle_deg",
    "opening_px",
    "jaw_px",
    "quality",
    "num_gt",
]


def _fill_from_checkpoint(cfg: DictConfig, hparams: Any) -> None:
    """``data.modality`` / ``data.input_size`` left unset take the checkpoint's values, and
    ``data.depth`` left unset the depth it was trained on (:func:`_fill_depth`)."""
    with open_dict(cfg):
        if cfg.data.get("modality") is None:
            cfg.data.modality = hparams.modality
        if cfg.data.get("input_size") is None:
            cfg.data.input_size = hparams.input_size
        _fill_depth(cfg)


def _takes_depth(data: DictConfig) -> bool:
    """Whether the data module of ``data`` has a ``depth`` choice (Jacquard-layout data)."""
    if data.get("format", "jacquard") != "jacquard":
        return False
    target = str(data.get("_target_", ""))
    return not target.endswith("CornellDataModule")


def _fill_depth(cfg: DictConfig) -> None:
    """``data.depth: null`` (``conf/eval.yaml``) becomes the checkpoint's training depth
    (:func:`pegg.inference.network.training_depth`) where the data has a depth choice, and is
    dropped where it has none (Cornell)."""
    if "depth" not in cfg.data or cfg.data.depth is not None:
        return
    if not _takes_depth(cfg.data):
        del cfg.data["depth"]
        return
    cfg.data.depth = training_depth(cfg.ckpt_path)
    print(
        f"eval: data.depth={cfg.data.depth} (the checkpoint's training depth; set data.depth= "
        "to override)"
    )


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


def _lifts(check: PhysicsCheck, label: Path, grasps: Grasps) -> bool:
    """Whether the best of an image's detected ``grasps`` lifts an object (``False`` if none)."""
    if len(grasps) == 0:
        return False

    def first(values: Any) -> np.ndarray:
        return np.asarray(values[:1].detach().cpu() if torch.is_tensor(values) else values[:1])

    best = Grasps(
        first(grasps.centers), first(grasps.angles), first(grasps.openings), first(grasps.jaws)
    )
    return bool(check(label, best))


def label_grasp(rects: torch.Tensor, index: int) -> Grasps:
    """The reference grasp of physics-checked scoring: one of image ``index``'s labelled
    rectangles ``(N, 4, 2)`` (network-input pixels), drawn uniformly with a generator seeded by
    ``index`` (the same label every run)."""
    rects = torch.as_tensor(rects).detach().cpu().to(torch.float64)
    if rects.shape[0] == 0:
        raise ValueError(f"image {index} has no labelled grasp to execute")
    pick = int(np.random.default_rng(index).integers(rects.shape[0]))
    centers, angles, openings, jaws = rectangles_to_grasps(rects[pick : pick + 1].numpy())
    return Grasps(centers, angles, openings, jaws)


def _top_quality(grasps: Grasps) -> float:
    """Quality of the best detection of an image (NaN when nothing was detected)."""
    quality = grasps.quality
    return float(quality[0]) if quality is not None and len(quality) else math.nan


def _rows(
    indices: list[int],
    names: list[str],
    num_gt: list[int],
    top: list[float],
    scores: dict[str, torch.Tensor],
) -> list[dict[str, Any]]:
    """``results.csv`` rows from the metric's per-image scores (see :data:`CSV_FIELDS`)."""
    rows = []
    for i, index in enumerate(indices):
        row, col, angle, opening, jaw = scores["grasp"][i].tolist()
        rows.append(
            {
                "index": index,
                "image": names[i],
                "correct": bool(scores["correct"][i]),
                "iou": float(scores["iou"][i]),
                "angle_error_deg": float(scores["angle_error"][i]),
                "row": row,
                "col": col,
                "angle_deg": math.degrees(angle),
                "opening_px": opening,
                "jaw_px": jaw,
                "quality": top[i],
                "num_gt": num_gt[i],
            }
        )
    return rows


def check_jacquard_output(data: DictConfig) -> None:
    """``jacquard_output=true`` needs Jacquard data (or synthetic data in its layout) seen
    without augmentation; raises ``ConfigError`` otherwise."""
    target = str(data.get("_target_", ""))
    jacquard = target.endswith("JacquardDataModule") or (
        target.endswith("SyntheticDataModule") and data.get("format") == "jacquard"
    )
    if not jacquard:
        raise ConfigError(
            "jacquard_output=true writes Jacquard's simulated-grasp-trial file: it needs "
            f"data=jacquard (or data=synthetic with data.format=jacquard), got {target}"
        )
    if data.get("augment"):
        raise ConfigError(
            "jacquard_output=true needs data.augment=false: the file holds grasps of the "
            "images as they are"
        )


def jacquard_lines(dataset: GraspDataset, index: int, grasps: Any) -> list[str]:
    """The submission lines of sample ``index`` of a Jacquard dataset (raw or prepared): per
    detected grasp, the image's name (``<n>_<object>``) then ``x;y;theta;w;h`` in the original
    image's pixels (scaled by the image side / ``input_size``, for any input size) and
    Jacquard's angle sign."""
    sample = dataset.samples[index]
    scale = labelled_image_side(sample.label_path) / dataset.input_size
    fields = [getattr(grasps, f).cpu().numpy() for f in ("centers", "angles", "openings", "jaws")]
    return [
        line for grasp in format_jacquard_grasps(*fields, scale) for line in (sample.name, grasp)
    ]


PhysicsCheck = Callable[[Path, Grasps], bool]
"""``check(label_path, grasp)``: whether ``grasp`` (one grasp, network-input pixels) on the image
of label file ``label_path`` lifts an object when executed (``pegg.sim.physics.PhysicsChecker``).
The image is named by its file, not by its position in the split being scored."""


def evaluate(
    cfg: DictConfig, physics: Callable[[str, int], PhysicsCheck] | None = None
) -> dict[str, Any]:
    """Score ``cfg.ckpt_path`` on ``cfg.data``'s ``cfg.split``; writes ``results.csv``,
    ``summary.json`` and ``pictures.png`` into the run's output folder and returns the summary.

    The accuracy is the module's :class:`~pegg.metrics.RectangleMetric` (the one validation and
    testing use); the per-image rows are that metric's kept scores. ``physics(data_root,
    input_size)``, when given, makes a :data:`PhysicsCheck` that executes each image's best
    grasp: ``results.csv`` gains a ``lifted`` column and the summary a ``lift_rate`` (an image
    without a detected grasp counts as not lifted). With ``cfg.physics_labels`` it also executes
    one labelled grasp per image (:func:`label_grasp`): the column ``label_lifted`` and the
    summary's ``label_lift_rate`` are what a network that hits the labels would lift, the
    reference for ``lift_rate``.
    """
    ckpt = check_checkpoint(cfg.ckpt_path)
    module = load_module(ckpt)
    hp = module.hparams
    _fill_from_checkpoint(cfg, hp)
    modality = check_modality(cfg.data.modality)
    check_checkpoint_matches(hp, modality)
    check_input_size(cfg.data.input_size, hp.model["name"], input_multiple(hp.model["name"]))
    check_data_root(cfg.data)
    if cfg.get("jacquard_output"):
        check_jacquard_output(cfg.data)
    check = None if physics is None else physics(str(cfg.data.root), int(cfg.data.input_size))
    check_labels = check is not None and bool(cfg.get("physics_labels"))
    if cfg.get("physics_labels") and check is None:
        raise ConfigError("physics_labels=true executes labelled grasps: it needs physics=true")

    datamodule = instantiate(cfg.data, _convert_="all")
    loader = _loader(datamodule, str(cfg.split))
    submission: list[str] | None = [] if cfg.get("jacquard_output") else None
    device = _device(str(cfg.get("device", "auto")))
    metric = module.make_metric(keep_results=True).to(device)
    backend, precision = str(cfg.get("backend", "torch")), str(cfg.get("precision", "fp32"))
    try:
        predictor = GraspPredictor(
            module,
            backend=backend,
            precision=precision,
            device=str(device),
            threads=cfg.get("threads"),
            input_size=int(cfg.data.input_size),
        )
    except InputError as error:
        raise ConfigError(f"backend={backend} precision={precision}: {error}") from error
    log.info("network: %s", predictor)
    out = output_dir(cfg)
    out.mkdir(parents=True, exist_ok=True)

    indices: list[int] = []
    names: list[str] = []
    num_gt: list[int] = []
    top: list[float] = []
    lifted: list[bool] = []
    label_lifted: list[bool] = []
    best: list[tuple[float, int, int, dict]] = []  # min-heap of the most confident images
    with torch.inference_mode():
        for batch in tqdm(loader, desc=f"evaluating {cfg.split}", unit="batch"):
            maps = [m.to(device) for m in predictor.maps(batch["x"])]
            quality, angle, opening = postprocess(*maps)
            metric.update(quality, angle, opening, [r.to(device) for r in batch["rects"]])
            grasps = detect_grasps(
                quality,
                angle,
                opening,
                k=metric.top_k,
                min_distance=metric.min_distance,
                threshold=metric.threshold,
            )
            for i, index in enumerate(batch["index"].tolist()):
                if submission is not None:
                    submission += jacquard_lines(loader.dataset, index, grasps[i])
                position = len(indices)
                indices.append(index)
                sample = loader.dataset.samples[index]
                names.append(sample.name)
                num_gt.append(int(batch["rects"][i].shape[0]))
                top.append(_top_quality(grasps[i]))
                if check is not None:
                    lifted.append(_lifts(check, sample.label_path, grasps[i]))
                if check is not None and check_labels:
                    reference = label_grasp(batch["rects"][i], index)
                    label_lifted.append(bool(check(sample.label_path, reference)))
                key = -1.0 if math.isnan(top[-1]) else top[-1]
                item = (
                    key,
                    index,
                    position,
                    {
                        "x": batch["x"][i],
                        "quality": quality[i],
                        "angle": angle[i],
                        "opening": opening[i],
                        "grasps": grasps[i],
                        "rects": batch["rects"][i],
                    },
                )
                if len(best) < int(cfg.num_pictures):
                    heapq.heappush(best, item)
                elif best and key > best[0][0]:
                    heapq.heapreplace(best, item)

    accuracy = float(metric.compute()) if indices else math.nan
    rows = _rows(indices, names, num_gt, top, metric.results())
    fields = list(CSV_FIELDS)
    if check is not None:
        fields.append("lifted")
        for row, lift in zip(rows, lifted, strict=True):
            row["lifted"] = lift
    if check_labels:
        fields.append("label_lifted")
        for row, lift in zip(rows, label_lifted, strict=True):
            row["label_lifted"] = lift
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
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
                title=f"image {index}: quality {key:.2f}, "
                f"{'correct' if rows[position]['correct'] else 'wrong'}",
            )
            for key, index, position, b in sorted(best, key=lambda item: item[:3], reverse=True)
        ]
        pictures = out / "pictures.png"
        save_png(np.concatenate(figures, axis=0), pictures)
    summary = {
        "checkpoint": str(ckpt),
        "model": hp.model["name"],
        "modality": modality,
        "input_size": int(cfg.data.input_size),
        "backend": predictor.backend,
        "precision": predictor.precision,
        "split": str(cfg.split),
        "images": len(rows),
        "correct": int(metric.correct),
        "accuracy": accuracy,
        **(
            {}
            if check is None
            else {
                "lifted": sum(lifted),
                "lift_rate": sum(lifted) / len(lifted) if lifted else math.nan,
            }
        ),
        **(
            {}
            if not check_labels
            else {
                "label_lifted": sum(label_lifted),
                "label_lift_rate": (
                    sum(label_lifted) / len(label_lifted) if label_lifted else math.nan
                ),
            }
        ),
        "results_csv": str(out / "results.csv"),
        "pictures": str(pictures) if pictures else None,
    }
    if submission is not None:
        (out / JACQUARD_OUTPUT).write_text("".join(f"{line}\n" for line in submission))
        summary["jacquard_output"] = str(out / JACQUARD_OUTPUT)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
