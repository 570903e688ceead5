"""Grasps on a user's own RGB-D files, written to a folder (what ``pegg-predict`` runs).

Each frame gets ``NAME.json`` (its grasps, best first, and how they were found) and ``NAME.png``
(the image with its grasps); ``grasps.csv`` holds every grasp of every frame
(:data:`~pegg.inference.grasp_records.CSV_FIELDS`). Every input is read and checked before
anything is written, and the files appear together (:func:`~pegg.inference.files.staged_folder`).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from pegg.inference.errors import InputError
from pegg.inference.files import staged_folder
from pegg.inference.frames import Frame, Intrinsics, read_frame, read_intrinsics
from pegg.inference.grasp_records import (
    CSV_FIELDS,
    MaxOpening,
    grasp_rows,
    keep_fitting,
    rows_grasps,
)
from pegg.inference.images import ImagePair, find_pairs
from pegg.inference.predictor import GraspPredictor, Prediction
from pegg.viz import draw_grasps, save_png

__all__ = ["DETECT_MANY", "PredictionRequest", "frame_record", "predict_files"]

DETECT_MANY = 100  # peaks considered before max_opening keeps the top_k that fit
UNITS = (
    "pixels of the image (row, col), radians/degrees anticlockwise on screen; "
    "metres in the camera frame (x right, y down, z forward) with intrinsics"
)


@dataclass(frozen=True)
class PredictionRequest:
    """What to predict and how: the network ``model`` (a checkpoint or an export) run by
    ``backend`` in ``precision`` on ``device``; colour/depth files or folders ``inputs``;
    output folder ``out`` (``force``: replace its files); ``depth_scale`` (metres per depth
    unit); ``intrinsics`` (JSON path); ``top_k`` grasps per frame within ``max_opening``;
    peaks of quality at least ``threshold``, ``min_distance`` input pixels apart."""

    model: str | Path
    inputs: Sequence[Path]
    out: Path
    depth_scale: float | None = None
    intrinsics: Path | None = None
    top_k: int = 5
    max_opening: MaxOpening | None = None
    threshold: float = 0.2
    min_distance: int = 20
    backend: str | None = None
    precision: str | None = None
    device: str = "cpu"
    threads: int | None = None
    force: bool = False

    def check(self) -> None:
        """Refuse (``InputError``) settings that contradict each other."""
        if self.top_k < 1:
            raise InputError(f"--top-k {self.top_k}: expected at least 1")
        if self.max_opening is not None and self.max_opening.metric and self.intrinsics is None:
            raise InputError(
                f"--max-opening {self.max_opening.describe()}: a length in metres needs "
                "--intrinsics (or give it in px)"
            )


def _predictor(request: PredictionRequest) -> GraspPredictor:
    return GraspPredictor(
        request.model,
        backend=request.backend,
        precision=request.precision,
        device=request.device,
        threads=request.threads,
        k=DETECT_MANY if request.max_opening is not None else request.top_k,
        min_distance=request.min_distance,
        threshold=request.threshold,
    )


def _frame_pairs(request: PredictionRequest, modality: str) -> list[ImagePair]:
    pairs = find_pairs(list(request.inputs), modality)
    names = [p.name for p in pairs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"two frames are both named {twice[0]!r}; outputs would collide")
    return pairs


def frame_record(
    frame: Frame,
    predictor: GraspPredictor,
    result: Prediction,
    request: PredictionRequest,
    rows: list[dict[str, Any]],
) -> dict[str, Any]:
    """The JSON of one frame: its files, the network, the crop, the settings and the grasps."""
    pair, crop = frame.pair, result.crop
    return {
        "image": pair.name,
        "rgb": str(pair.rgb) if pair.rgb else None,
        "depth": str(pair.depth) if pair.depth else None,
        "network": {
            "source": predictor.source,
            "model": predictor.model,
            "modality": predictor.modality,
            "input_size": predictor.input_size,
            "backend": predictor.backend,
            "precision": predictor.precision,
        },
        "crop": {"top": crop.top, "left": crop.left, "side": crop.side, "size": crop.size},
        "depth_scale": request.depth_scale,
        "intrinsics": None if frame.camera is None else frame.camera.to_json(),
        "max_opening": None if request.max_opening is None else request.max_opening.describe(),
        "units": UNITS,
        "grasps": rows,
    }


def _write_frame(
    staging: Path, frame: Frame, predictor: GraspPredictor, request: PredictionRequest
) -> list[dict[str, Any]]:
    """Predict ``frame``, write its JSON and picture into ``staging``; its kept records."""
    result = predictor.predict(frame.rgb, frame.depth)
    rows = keep_fitting(
        grasp_rows(result.grasps, frame.depth, frame.camera), request.max_opening, request.top_k
    )
    record = frame_record(frame, predictor, result, request, rows)
    (staging / f"{frame.pair.name}.json").write_text(json.dumps(record, indent=2) + "\n")
    background = frame.rgb if frame.rgb is not None else frame.depth
    save_png(draw_grasps(background, rows_grasps(rows)), staging / f"{frame.pair.name}.png")
    return rows


def _write_csv(path: Path, table: list[dict[str, Any]]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        writer.writeheader()
        writer.writerows(table)


def predict_files(request: PredictionRequest, progress: bool = True) -> tuple[Path, int, int]:
    """Predict every frame of ``request`` into its output folder (module docstring); returns
    the folder, the frames and the grasps written. Bad input is an ``InputError`` (or another
    ``pegg.errors.UserError``) before anything is written."""
    request.check()
    predictor = _predictor(request)
    intrinsics: Intrinsics | None = None
    if request.intrinsics:
        intrinsics = read_intrinsics(request.intrinsics)
    pairs = _frame_pairs(request, predictor.modality)
    for pair in pairs:  # read and check every input before writing anything
        read_frame(pair, request.depth_scale, intrinsics)
    outputs = [f"{p.name}{suffix}" for p in pairs for suffix in (".json", ".png")]
    table: list[dict[str, Any]] = []
    with staged_folder(request.out, [*outputs, "grasps.csv"], request.force) as staging:
        for pair in tqdm(pairs, desc="predicting", unit="image", disable=not progress):
            frame = read_frame(pair, request.depth_scale, intrinsics)
            rows = _write_frame(staging, frame, predictor, request)
            table += [
                {"image": pair.name, **{k: r.get(k, "") for k in CSV_FIELDS[1:]}} for r in rows
            ]
        _write_csv(staging / "grasps.csv", table)
    return request.out, len(pairs), len(table)
