"""Evaluation of a checkpoint: accuracy, per-image results (CSV) and pictures of grasps.

The network runs in a :class:`pegg.inference.GraspPredictor`, so ``backend=`` (``torch``,
``onnxruntime``, ``openvino``) and ``precision=`` (``fp32``, ``bf16``) score exactly what a
deployment runs.
"""

from __future__ import annotations

import csv
import heapq
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, open_dict
from tqdm import tqdm

from pegg import atomic
from pegg.cpu import cpu_line
from pegg.data.dataset import GraspDataset
from pegg.data.jacquard import format_jacquard_grasps, labelled_image_side
from pegg.data.scenes import mask_path, read_set_camera, scene_truth
from pegg.detection import TOP_K, Detection, detect_grasps
from pegg.devices import resolve_device
from pegg.errors import DataError
from pegg.geometry import Grasps, rectangles_to_grasps
from pegg.inference import GraspPredictor, InputError
from pegg.plausibility import grasp_slots, plausibility_scores, plausible_grasps
from pegg.training.checkpoint import check_checkpoint, load_module, read_card
from pegg.training.checks import (
    ConfigError,
    check_checkpoint_matches,
    check_data_root,
    config_input_size,
    config_modality,
)
from pegg.training.pictures import prediction_figure
from pegg.training.results import output_dir
from pegg.viz import save_png

log = logging.getLogger(__name__)

#: The lineage's Jacquard simulated-grasp-trial submission, written with ``jacquard_output=true``.
JACQUARD_OUTPUT = "jacquard_output.txt"

RESULTS_CSV_FIELDS = [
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
    """``data.depth: null`` and ``data.holes: null`` (``conf/eval.yaml``) become the depth and
    hole rule of the checkpoint's card (:mod:`pegg.card`) where the data has a depth choice, and
    are dropped where it has none (Cornell)."""
    card = None
    for key, what in (("depth", "training depth"), ("holes", "depth hole rule")):
        if key not in cfg.data or cfg.data[key] is not None:
            continue
        if not _takes_depth(cfg.data):
            del cfg.data[key]
            continue
        card = card or read_card(cfg.ckpt_path)
        cfg.data[key] = getattr(card, key)
        print(f"eval: data.{key}={cfg.data[key]} (the checkpoint's {what}; data.{key}= overrides)")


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
        first(grasps.centres), first(grasps.angles), first(grasps.openings), first(grasps.jaws)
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
    centres, angles, openings, jaws = rectangles_to_grasps(rects[pick : pick + 1].numpy())
    return Grasps(centres, angles, openings, jaws)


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
    """``results.csv`` rows from the metric's per-image scores (see :data:`RESULTS_CSV_FIELDS`)."""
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


def _jacquard_layout(data: DictConfig) -> bool:
    """Whether ``data`` is Jacquard data (or synthetic data in its layout)."""
    target = str(data.get("_target_", ""))
    return target.endswith("JacquardDataModule") or (
        target.endswith("SyntheticDataModule") and data.get("format") == "jacquard"
    )


def check_jacquard_output(data: DictConfig) -> None:
    """``jacquard_output=true`` needs Jacquard data (or synthetic data in its layout) seen
    without augmentation; raises ``ConfigError`` otherwise."""
    target = str(data.get("_target_", ""))
    if not _jacquard_layout(data):
        raise ConfigError(
            "jacquard_output=true writes Jacquard's simulated-grasp-trial file: it needs "
            f"data=jacquard (or data=synthetic with data.format=jacquard), got {target}"
        )
    if data.get("augment"):
        raise ConfigError(
            "jacquard_output=true needs data.augment=false: the file holds grasps of the "
            "images as they are"
        )


def jacquard_submission_lines(dataset: GraspDataset, index: int, grasps: Any) -> list[str]:
    """The submission lines of sample ``index`` of a Jacquard dataset (raw or prepared): per
    detected grasp, the image's name (``<n>_<object>``) then ``x;y;theta;w;h`` in the original
    image's pixels (scaled by the image side / ``input_size``, for any input size) and
    Jacquard's angle sign."""
    sample = dataset.samples[index]
    scale = labelled_image_side(sample.label_path) / dataset.input_size
    centres, angles, openings, jaws = (
        getattr(grasps, f).cpu().numpy() for f in ("centres", "angles", "openings", "jaws")
    )
    lines = format_jacquard_grasps(centres, angles, openings, jaws, scale)
    return [line for grasp in lines for line in (sample.name, grasp)]


PhysicsCheck = Callable[[Path, Grasps], bool]
"""``check(label_path, grasp)``: whether ``grasp`` (one grasp, network-input pixels) on the image
of label file ``label_path`` lifts an object when executed (``pegg.sim.physics.PhysicsChecker``).
The image is named by its file, not by its position in the split being scored."""


PLAUSIBLE_TOP = TOP_K
"""How many of each image's best grasps the plausibility score judges (:mod:`pegg.plausibility`;
:data:`pegg.detection.TOP_K`)."""


@dataclass
class _Plausibility:
    """The plausibility score's inputs and per-image results (images with object masks)."""

    camera: dict[str, Any]
    input_size: int
    #: per image, whether each of its best PLAUSIBLE_TOP slots holds a plausible grasp
    plausible: list[np.ndarray] = field(default_factory=list)

    def judge(
        self, dataset: GraspDataset, indices: list[int], found: Detection, metric: Any
    ) -> None:
        """Score the best :data:`PLAUSIBLE_TOP` grasps of a batch (detected once, on the
        batch's post-processed maps, with the metric's peak settings)."""
        top = detect_grasps(
            found.quality,
            found.angle,
            found.opening_px,
            k=PLAUSIBLE_TOP,
            min_distance=metric.min_distance,
            threshold=metric.threshold,
        )
        truths = []
        for index in indices:
            label = dataset.samples[index].label_path
            truth = scene_truth(label, self.camera, self.input_size)
            if truth is None:
                raise DataError(f"{label}: no object mask {mask_path(label).name} or perfect depth")
            truths.append(truth)
        plausible = plausible_grasps(
            *grasp_slots(top, PLAUSIBLE_TOP),
            np.stack([t.mask for t in truths]),
            np.stack([t.depth for t in truths]),
            np.array([t.fx for t in truths]),
            cameras=[t.camera for t in truths if t.camera is not None] or None,
        )
        self.plausible += list(plausible)

    def summary(self) -> dict[str, float]:
        """``top1_plausible`` and ``top5_plausible_share`` of the images judged so far."""
        return plausibility_scores(np.stack(self.plausible), PLAUSIBLE_TOP)


def _plausibility(cfg: DictConfig, dataset: GraspDataset) -> _Plausibility | None:
    """The plausibility score of a set in the Jacquard layout with object masks and a
    ``camera.json`` seen without augmentation (``None`` otherwise, with the reason logged)."""
    why = None
    camera = read_set_camera(Path(str(cfg.data.root)).expanduser())
    if not _jacquard_layout(cfg.data):
        why = "not the Jacquard layout (no object masks)"
    elif cfg.data.get("augment"):
        why = "data.augment=true (the masks would not match the images)"
    elif camera is None:
        why = "the set has no camera.json (no focal length for openings in metres)"
    elif not dataset.samples or not mask_path(dataset.samples[0].label_path).is_file():
        why = "the set has no object masks"
    if why is not None:
        log.info("no plausibility score: %s", why)
        return None
    assert camera is not None
    return _Plausibility(camera, int(cfg.data.input_size))


@dataclass
class _Images:
    """What evaluation keeps of each scored image, in loader order, and the pictures' heap."""

    num_pictures: int
    indices: list[int] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    num_gt: list[int] = field(default_factory=list)
    top: list[float] = field(default_factory=list)
    lifted: list[bool] = field(default_factory=list)
    label_lifted: list[bool] = field(default_factory=list)
    submission: list[str] | None = None
    #: min-heap of the most confident images: (quality or -1, index, position, picture inputs)
    best: list[tuple[float, int, int, dict]] = field(default_factory=list)

    def keep_picture(self, key: float, index: int, position: int, picture: dict) -> None:
        item = (key, index, position, picture)
        if len(self.best) < self.num_pictures:
            heapq.heappush(self.best, item)
        elif self.best and key > self.best[0][0]:
            heapq.heapreplace(self.best, item)


def _checked_module(cfg: DictConfig) -> tuple[Path, Any, str]:
    """The checkpoint file, its ``GraspModule`` and the modality, after the config checks
    (``data.modality`` / ``data.input_size`` left unset take the checkpoint's)."""
    ckpt = check_checkpoint(cfg.ckpt_path)
    module = load_module(ckpt)
    hp = module.hparams
    _fill_from_checkpoint(cfg, hp)
    modality = config_modality(cfg.data.modality)
    check_checkpoint_matches(hp, modality)
    config_input_size(cfg.data.input_size, hp["model"]["name"])
    check_data_root(cfg.data)
    if cfg.get("jacquard_output"):
        check_jacquard_output(cfg.data)
    return ckpt, module, modality


def _physics_check(
    cfg: DictConfig, physics: Callable[[str, int], PhysicsCheck] | None
) -> tuple[PhysicsCheck | None, bool]:
    """The physics check of detected grasps (``None`` without ``physics``) and whether
    labelled grasps are executed too (``physics_labels``)."""
    check = None if physics is None else physics(str(cfg.data.root), int(cfg.data.input_size))
    if cfg.get("physics_labels") and check is None:
        raise ConfigError("physics_labels=true executes labelled grasps: it needs physics=true")
    return check, check is not None and bool(cfg.get("physics_labels"))


def _predictor(cfg: DictConfig, module: Any, device: torch.device) -> GraspPredictor:
    """The module in the configured ``backend`` and ``precision`` (a refusal: ``ConfigError``)."""
    backend, precision = str(cfg.get("backend", "torch")), str(cfg.get("precision", "auto"))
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
    log.info("%s", cpu_line(precision=f"{predictor.precision} (precision={precision})"))
    return predictor


def _keep_batch(
    images: _Images,
    batch: dict[str, Any],
    found: Detection,
    dataset: GraspDataset,
    check: PhysicsCheck | None,
    check_labels: bool,
) -> None:
    """Record each image of a scored batch: its row's fields, its Jacquard lines, its physics
    checks and, if it is among the most confident, its picture."""
    for i, index in enumerate(batch["index"].tolist()):
        grasps = found.grasps[i]
        if images.submission is not None:
            images.submission += jacquard_submission_lines(dataset, index, grasps)
        position = len(images.indices)
        sample = dataset.samples[index]
        images.indices.append(index)
        images.names.append(sample.name)
        images.num_gt.append(int(batch["rects"][i].shape[0]))
        images.top.append(_top_quality(grasps))
        if check is not None:
            images.lifted.append(_lifts(check, sample.label_path, grasps))
        if check is not None and check_labels:
            reference = label_grasp(batch["rects"][i], index)
            images.label_lifted.append(bool(check(sample.label_path, reference)))
        top = images.top[-1]
        picture = {
            "x": batch["x"][i],
            "quality": found.quality[i],
            "angle": found.angle[i],
            "opening": found.opening_px[i],
            "grasps": grasps,
            "rects": batch["rects"][i],
        }
        images.keep_picture(-1.0 if math.isnan(top) else top, index, position, picture)


def _score(
    loader: Any,
    predictor: GraspPredictor,
    metric: Any,
    images: _Images,
    device: torch.device,
    check: PhysicsCheck | None,
    check_labels: bool,
    split: str,
    plausibility: _Plausibility | None = None,
) -> None:
    """Run the predictor over ``loader``: each batch's grasps are detected once
    (``metric.detect``), scored by ``metric`` and recorded in ``images``; with
    ``plausibility``, the batch's best five grasps are detected once more and judged."""
    with torch.inference_mode():
        for batch in tqdm(loader, desc=f"evaluating {split}", unit="batch"):
            found = metric.detect([m.to(device) for m in predictor.maps(batch["x"])])
            rects = [r.to(device) for r in batch["rects"]]
            metric.update(found.quality, found.angle, found.opening_px, rects, found.grasps)
            _keep_batch(images, batch, found, loader.dataset, check, check_labels)
            if plausibility is not None:
                plausibility.judge(loader.dataset, batch["index"].tolist(), found, metric)


def _write_results(
    path: Path,
    rows: list[dict[str, Any]],
    images: _Images,
    check: Any,
    check_labels: bool,
    plausibility: _Plausibility | None = None,
) -> None:
    """``results.csv``: :data:`RESULTS_CSV_FIELDS`, then ``lifted`` / ``label_lifted`` when checked,
    then ``top1_plausible`` / ``top5_plausible_share`` for sets with object masks."""
    fields = list(RESULTS_CSV_FIELDS)
    if check is not None:
        fields.append("lifted")
        for row, lift in zip(rows, images.lifted, strict=True):
            row["lifted"] = lift
    if check_labels:
        fields.append("label_lifted")
        for row, lift in zip(rows, images.label_lifted, strict=True):
            row["label_lifted"] = lift
    if plausibility is not None:
        fields += ["top1_plausible", f"top{PLAUSIBLE_TOP}_plausible_share"]
        for row, slots in zip(rows, plausibility.plausible, strict=True):
            row["top1_plausible"] = bool(slots[0])
            row[f"top{PLAUSIBLE_TOP}_plausible_share"] = float(slots.mean())
    with atomic.replacing(path, newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)


def _write_pictures(
    path: Path, best: list[tuple[float, int, int, dict]], rows: list[dict], modality: str
) -> Path | None:
    """``pictures.png`` of the most confident images, best first (``None`` when none)."""
    if not best:
        return None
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
    save_png(np.concatenate(figures, axis=0), path)
    return path


def _rate(kept: list[bool]) -> float:
    return sum(kept) / len(kept) if kept else math.nan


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
    ckpt, module, modality = _checked_module(cfg)
    check, check_labels = _physics_check(cfg, physics)
    loader = _loader(instantiate(cfg.data, _convert_="all"), str(cfg.split))
    device = resolve_device(str(cfg.get("device", "auto")))
    metric = module.make_metric(keep_results=True).to(device)
    predictor = _predictor(cfg, module, device)
    out = output_dir(cfg)
    out.mkdir(parents=True, exist_ok=True)

    images = _Images(int(cfg.num_pictures), submission=[] if cfg.get("jacquard_output") else None)
    plausibility = _plausibility(cfg, loader.dataset)
    _score(
        loader, predictor, metric, images, device, check, check_labels, str(cfg.split), plausibility
    )

    accuracy = float(metric.compute()) if images.indices else math.nan
    rows = _rows(images.indices, images.names, images.num_gt, images.top, metric.results())
    _write_results(out / "results.csv", rows, images, check, check_labels, plausibility)
    pictures = _write_pictures(out / "pictures.png", images.best, rows, modality)
    summary = {
        "checkpoint": str(ckpt),
        "model": module.hparams.model["name"],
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
            else {"lifted": sum(images.lifted), "lift_rate": _rate(images.lifted)}
        ),
        **(
            {}
            if not check_labels
            else {
                "label_lifted": sum(images.label_lifted),
                "label_lift_rate": _rate(images.label_lifted),
            }
        ),
        **({} if plausibility is None or not plausibility.plausible else plausibility.summary()),
        "results_csv": str(out / "results.csv"),
        "pictures": str(pictures) if pictures else None,
    }
    if images.submission is not None:
        atomic.write_text(out / JACQUARD_OUTPUT, "".join(f"{line}\n" for line in images.submission))
        summary["jacquard_output"] = str(out / JACQUARD_OUTPUT)
    atomic.write_json(out / "summary.json", summary, indent=2)
    return summary
