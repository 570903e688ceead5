"""Grasps on a user's own RGB-D files, written to a folder (what ``pegg-predict`` runs).

Each frame gets ``NAME.json`` (its grasps, best first, and how they were found) and ``NAME.png``
(:func:`~pegg.inference.files.pictures.prediction_picture`: the grasps with their ranks, tiles,
region and a legend); ``grasps.csv`` holds every grasp of every frame
(:data:`~pegg.inference.files.records.GRASPS_CSV_FIELDS`). With intrinsics the frames go through the
metric-scale tiled path (:mod:`pegg.inference.metric.grasps`; a ``roi`` or workspace mask limits
it), without them through the centred crop, with a note of what is lost. Every input is read and
checked before anything is written, and the files appear together
(:func:`~pegg.inference.files.staging.staged_folder`).
"""

from __future__ import annotations

import csv
import json
import sys
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from pegg.data.files import imread_quietly
from pegg.detection import MIN_DISTANCE_PX, THRESHOLD, TOP_K
from pegg.devices import device_problem
from pegg.inference.errors import InputError
from pegg.inference.files.frames import Frame, Intrinsics, read_frame, read_intrinsics
from pegg.inference.files.images import ImagePair, explicit_pair, find_pairs
from pegg.inference.files.pictures import prediction_picture
from pegg.inference.files.records import (
    GRASPS_CSV_FIELDS,
    MaxOpening,
    keep_fitting,
)
from pegg.inference.files.staging import staged_folder
from pegg.inference.metric.grasps import check_intrinsics
from pegg.inference.metric.jaws import JawCheck
from pegg.inference.metric.plane import Plane, fit_plane
from pegg.inference.metric.shortfall import border_share, peak_census, shortfall_line
from pegg.inference.metric.tiling import check_region
from pegg.inference.predictor import NO_SCALE, GraspPredictor, ScaleWarning
from pegg.inference.result import Prediction
from pegg.sanity import check_frame as frame_sanity
from pegg.threads import one_blas_thread
from pegg.viz import save_png

__all__ = [
    "DETECT_MANY",
    "FrameSearch",
    "PredictionRequest",
    "PredictionSummary",
    "found_beside",
    "frame_record",
    "predict_files",
    "predict_frame",
    "read_workspace_mask",
    "request_predictor",
    "write_frame",
]

DETECT_MANY = 100  # peaks considered before max_opening keeps the top_k that fit
UNITS = (
    "pixels of the image (row, col), radians/degrees anticlockwise on screen; "
    "metres in the camera frame (x right, y down, z forward) with intrinsics"
)


@dataclass(frozen=True)
class PredictionRequest:
    """What to predict and how: the network ``model`` (a checkpoint or an export) run by
    ``backend`` in ``precision`` on ``device``; colour/depth files or folders ``inputs``
    (``depth``: the depth file of each colour input, in order, instead of pairing by name);
    output folder ``out`` (``force``: replace its files); ``depth_scale`` (metres per depth
    unit); ``intrinsics`` (JSON path: the metric-scale path), ``roi`` ``(x, y, w, h)`` and
    ``workspace_mask`` (an image, nonzero = search) limiting it, ``scale`` (metres per input
    pixel, overriding the model's record), ``depth_input`` (``depth`` or ``height`` above
    the plane, :mod:`pegg.inference.metric.grasps`); ``jaw_check``: on the metric-scale path, widen
    openings until both fingers clear the object and drop grasps with no room for a finger
    (:mod:`pegg.inference.metric.jaws`; a metric ``max_opening`` is its widest opening); ``checks``:
    on the metric-scale path, the executability checks and their ranking
    (:mod:`pegg.executability`); ``sanity``: the input sanity rules (:mod:`pegg.sanity`) per
    frame, ``off``, ``warn`` (one ``pegg: warning:`` line each on stderr) or ``strict`` (an
    error before the network runs); ``top_k``
    grasps per frame within ``max_opening``; peaks of quality above ``threshold``,
    ``min_distance`` input pixels apart."""

    model: str | Path
    inputs: Sequence[Path]
    out: Path
    depth: Sequence[Path] = ()
    depth_scale: float | None = None
    intrinsics: Path | None = None
    roi: tuple[int, int, int, int] | None = None
    workspace_mask: Path | None = None
    scale: float | None = None
    depth_input: str = "depth"
    top_k: int = TOP_K
    max_opening: MaxOpening | None = None
    jaw_check: bool = True
    checks: bool = True
    sanity: str = "warn"
    threshold: float = THRESHOLD
    min_distance: int = MIN_DISTANCE_PX
    backend: str | None = None
    precision: str | None = None
    device: str = "cpu"
    threads: int | None = None
    force: bool = False

    def check(self) -> None:
        """Refuse (``InputError``) settings that cannot be or contradict each other."""
        if self.top_k < 1:
            raise InputError(f"--top-k {self.top_k}: expected at least 1")
        if self.min_distance < 0:
            raise InputError(
                f"--min-distance {self.min_distance}: expected input pixels >= 0 (default "
                f"{MIN_DISTANCE_PX})"
            )
        if self.scale is not None and not self.scale > 0:
            raise InputError(f"--scale {self.scale:g}: expected metres per input pixel > 0")
        if self.threshold is not None and not np.isfinite(self.threshold):
            raise InputError(
                f"--threshold {self.threshold}: expected a finite quality (default {THRESHOLD})"
            )
        if self.threads is not None and self.threads < 1:
            raise InputError(f"--threads {self.threads}: expected at least 1")
        if problem := device_problem(str(self.device)):
            raise InputError(problem)
        if self.max_opening is not None and self.max_opening.metric and self.intrinsics is None:
            raise InputError(
                f"--max-opening {self.max_opening.describe()}: a length in metres needs "
                "--intrinsics (or give it in px)"
            )
        metric_only = (
            ("--roi", self.roi),
            ("--workspace-mask", self.workspace_mask),
            ("--depth-input height", self.depth_input if self.depth_input != "depth" else None),
        )
        for flag, value in metric_only:
            if value is not None and self.intrinsics is None:
                raise InputError(f"{flag}: needs --intrinsics (the metric-scale tiled path)")
        if self.depth and len(self.depth) != len(self.inputs):
            raise InputError(
                f"--depth given {len(self.depth)} time(s) for {len(self.inputs)} colour "
                "input(s); give one --depth per colour image, in order"
            )


@dataclass
class PredictionSummary:
    """What :func:`predict_files` did: the folder, the frames and grasps written and the notes
    for the user (one line each: the missing scale, why a frame gave fewer grasps)."""

    out: Path
    frames: int
    grasps: int
    notes: list[str] = field(default_factory=list)


def request_predictor(request: PredictionRequest) -> GraspPredictor:
    """The predictor ``request`` asks for (its network, runtime and detection settings)."""
    return GraspPredictor(
        request.model,
        backend=request.backend,
        precision=request.precision,
        device=request.device,
        threads=request.threads,
        k=DETECT_MANY if request.max_opening is not None else request.top_k,
        min_distance=request.min_distance,
        threshold=request.threshold,
        scale=request.scale,
    )


def _frame_pairs(request: PredictionRequest, modality: str) -> list[ImagePair]:
    if request.depth:
        pairs = [
            explicit_pair(c, d, modality)
            for c, d in zip(request.inputs, request.depth, strict=True)
        ]
    else:
        pairs = find_pairs(list(request.inputs), modality)
    names = [p.name for p in pairs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"two frames are both named {twice[0]!r}; outputs would collide")
    return pairs


def read_workspace_mask(path: Path) -> np.ndarray:
    """A workspace mask image (any single-channel or colour image): nonzero pixels are searched."""
    image = imread_quietly(path, cv2.IMREAD_UNCHANGED)
    if image is None:
        state = "is missing" if not path.exists() else "is corrupt or not an image"
        raise InputError(f"--workspace-mask {path}: cannot read the mask (the file {state})")
    return (image.reshape(*image.shape[:2], -1) != 0).any(axis=2)


@dataclass(frozen=True)
class FrameSearch:
    """The frames' shared settings, read once: the intrinsics and the region to search."""

    intrinsics: Intrinsics | None
    roi: tuple[int, int, int, int] | None
    mask: np.ndarray | None


#: The checked frames kept in memory between the check of every input and the predictions
#: (bytes of their arrays); the frames beyond it are read again when their turn comes (their
#: fitted planes are kept, a few numbers each).
KEPT_FRAME_BYTES = 512 * 2**20


def _check_frame(frame: Frame, search: FrameSearch) -> Plane | None:
    """Refuse a frame the metric path cannot take before anything is written; its fitted
    table plane (``None`` on the centred crop), which its prediction then takes."""
    if frame.camera is None or frame.depth is None:
        return None
    name = frame.pair.depth or frame.pair.name
    try:
        check_intrinsics(frame.camera, frame.depth.shape)
        check_region(frame.depth.shape, search.roi, search.mask)
        return fit_plane(frame.depth, frame.camera)
    except InputError as error:
        raise type(error)(f"{name}: {error}") from error


def _frame_bytes(frame: Frame) -> int:
    return sum(a.nbytes for a in (frame.rgb, frame.depth) if a is not None)


def frame_record(
    frame: Frame,
    predictor: GraspPredictor,
    result: Prediction,
    request: PredictionRequest,
    rows: list[dict[str, Any]],
) -> dict[str, Any]:
    """The JSON of one frame: its files, the network, how the input was made (the crop, or
    the plane, scale and tiles), the settings and the grasps."""
    pair = frame.pair
    record: dict[str, Any] = {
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
            "scale": None if predictor.scale is None else predictor.scale.to_json(),
        },
    }
    if result.metric is not None:
        tiling, plane = result.tiling, result.plane
        record["metric"] = {
            "plane": {
                "normal": [float(v) for v in plane.normal],
                "distance_m": plane.distance_m,
                "inliers": plane.inliers,
            },
            "frame_m_per_px": result.frame_m_per_px,
            "input_m_per_px": result.scale.m_per_px,
            "factor": tiling.factor,
            "tiles": [[round(float(v), 2) for v in box] for box in tiling.frame_boxes()],
            "roi": None if request.roi is None else list(request.roi),
            "workspace_mask": None
            if request.workspace_mask is None
            else str(request.workspace_mask),
        }
    else:
        crop = result.crop
        record["crop"] = {"top": crop.top, "left": crop.left, "side": crop.side, "size": crop.size}
    return record | {
        "depth_scale": request.depth_scale,
        "intrinsics": None if frame.camera is None else frame.camera.to_json(),
        "max_opening": None if request.max_opening is None else request.max_opening.describe(),
        "units": UNITS,
        "grasps": rows,
    }


def _shortfall(
    frame: Frame,
    predictor: GraspPredictor,
    result: Prediction,
    request: PredictionRequest,
    found: int,
    kept: int,
) -> str | None:
    if kept >= request.top_k:
        return None
    metric = result.metric is not None
    md = request.min_distance
    if metric:
        assert result.pass_quality is not None
        md = md if result.peak_distance_px is None else result.peak_distance_px
        census = peak_census(result.pass_quality, md, request.threshold)
        census |= {k: v for k, v in result.counts.items() if k != "tile_grasps"}
    else:
        quality = result.quality.detach().cpu().numpy()
        census = peak_census(quality, request.min_distance, request.threshold)
    census["too_wide"] = found - kept if request.max_opening is not None else 0
    size = predictor.input_size
    border = f"--min-distance {md} px: no peak within {md} px of an edge, "
    border += f"{100 * border_share(size, md):.0f} % of the {size} px input's side"
    if metric:
        border = f"{md} px: the peaks' spacing; tiles overlap and the canvas is padded by it"
    duplicates = "closer than --min-distance at the network's scale"
    if predictor.scale is not None:
        duplicates = f"within {1000 * md * predictor.scale.m_per_px:.0f} mm on one object"
    settings = {
        "threshold": f"{request.threshold:g}",
        "min_distance": border,
        "max_opening": "" if request.max_opening is None else request.max_opening.describe(),
        "duplicates": duplicates,
    }
    return shortfall_line(frame.pair.name, kept, request.top_k, census, settings)


def predict_frame(
    frame: Frame,
    predictor: GraspPredictor,
    request: PredictionRequest,
    search: FrameSearch,
    plane: Plane | None = None,
) -> Prediction:
    """The prediction of one frame with the settings of ``request`` (its sanity rules first,
    then the metric path where the frame has a camera, else the centred crop); ``plane``: the
    frame's table plane where it was fitted already (fitted here when ``None``)."""
    if request.sanity != "off":  # before the network: a strict refusal costs nothing more
        for line in frame_sanity(frame.rgb, frame.depth, frame.camera, request.sanity == "strict"):
            print(f"pegg: warning: {frame.pair.name}: {line}", file=sys.stderr)
    if frame.camera is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ScaleWarning)  # said once by predict_files
            return predictor.predict(frame.rgb, frame.depth, sanity="off", colour_order="rgb")
    assert frame.depth is not None
    return predictor.predict(
        frame.rgb,
        frame.depth,
        intrinsics=frame.camera,
        roi=search.roi,
        workspace_mask=search.mask,
        depth_input=request.depth_input,
        jaws=_jaws(request),
        checks=request.checks,
        plane=plane,
        sanity="off",  # run above, as the request says
        colour_order="rgb",  # read by pegg.inference.files.images, which converts
    )


def _jaws(request: PredictionRequest) -> bool | JawCheck:
    """The jaw check of ``request``: off, the default, or with the user's metric gripper."""
    limit = request.max_opening
    if not request.jaw_check:
        return False
    return JawCheck(max_opening_m=limit.value) if limit is not None and limit.metric else True


def write_frame(
    staging: Path,
    frame: Frame,
    predictor: GraspPredictor,
    request: PredictionRequest,
    search: FrameSearch,
    note: Callable[[str], None] | None,
    picture: bool = True,
    plane: Plane | None = None,
    result: Prediction | None = None,
) -> tuple[list[dict[str, Any]], Prediction]:
    """Predict ``frame`` (unless its ``result`` is given: :func:`predict_frame`, made ahead
    on another thread by a stream), write its JSON and (with ``picture``) its picture into
    ``staging``; its kept records and the prediction. ``note`` is told why fewer than
    ``top_k`` grasps came back (``None``: not worked out; a stream counts them instead).
    ``plane``: the frame's table plane where it was fitted already (fitted here when
    ``None``)."""
    if result is None:
        result = predict_frame(frame, predictor, request, search, plane)
    found = result.records()
    if result.metric is not None:
        tiles, legend = (
            result.tiling.frame_boxes(),
            [
                (
                    f"{len(result.tiling.starts)} tiles of {predictor.input_size} px"
                    if len(result.tiling.starts) > 1
                    else "one pass of {} x {} px".format(*result.tiling.canvas[::-1])
                ),
                f"{1000 * result.scale.m_per_px:.2f} mm/input px "
                f"(frame {1000 * result.frame_m_per_px:.2f})",
                f"table {result.plane.distance_m:.3f} m away",
            ],
        )
    else:
        tiles, legend = None, ["centred crop: no metric scale"]
    rows = keep_fitting(found, request.max_opening, request.top_k)
    if note is not None:
        short = _shortfall(frame, predictor, result, request, len(found), len(rows))
        if short:
            note(f"note: {short}")
    record = frame_record(frame, predictor, result, request, rows)
    (staging / f"{frame.pair.name}.json").write_text(json.dumps(record, indent=2) + "\n")
    if picture:
        background = frame.rgb if frame.rgb is not None else frame.depth
        assert background is not None
        drawn = prediction_picture(background, rows, tiles, search.roi, search.mask, legend)
        save_png(drawn, staging / f"{frame.pair.name}.png")
    return rows, result


def _write_csv(path: Path, table: list[dict[str, Any]]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=GRASPS_CSV_FIELDS)
        writer.writeheader()
        writer.writerows(table)


def _search(request: PredictionRequest) -> FrameSearch:
    intrinsics = read_intrinsics(request.intrinsics) if request.intrinsics else None
    mask = read_workspace_mask(request.workspace_mask) if request.workspace_mask else None
    return FrameSearch(intrinsics, request.roi, mask)


def found_beside(pairs: Sequence[ImagePair], intrinsics: bool, mask: bool) -> list[str]:
    """Notes naming the camera metadata (with ``intrinsics``: none was given) and the mask
    (with ``mask``) found beside the frames, and the flag that uses them (they are never used
    unasked)."""
    notes = []
    metas = sorted({p.meta for p in pairs if p.meta is not None})
    masks = sorted({p.mask for p in pairs if p.mask is not None})
    if intrinsics and metas:
        more = f" (and {len(metas) - 1} more)" if len(metas) > 1 else ""
        notes.append(
            f"note: found camera metadata {metas[0]}{more} beside the frames: give "
            f"--intrinsics {metas[0]} for metric-scale grasps"
        )
    if mask and masks:
        more = f" (and {len(masks) - 1} more)" if len(masks) > 1 else ""
        notes.append(
            f"note: found the mask {masks[0]}{more} beside the frames: give --workspace-mask "
            f"{masks[0]} to search only its pixels"
        )
    return notes


def predict_files(request: PredictionRequest, progress: bool = True) -> PredictionSummary:
    """Predict every frame of ``request`` into its output folder (module docstring). Bad
    input is an ``InputError`` (or another ``pegg.errors.UserError``) before anything is
    written."""
    request.check()
    predictor = request_predictor(request)
    search = _search(request)
    if search.intrinsics is not None and predictor.scale is None:
        raise InputError(
            f"{predictor.source}: records no training scale (metres per input pixel), which "
            "--intrinsics needs; give --scale M_PER_PX"
        )
    pairs = _frame_pairs(request, predictor.modality)
    if search.intrinsics is not None and not all(p.depth for p in pairs):
        raise InputError("--intrinsics: metric-scale prediction needs each frame's depth")
    # read and check every input before writing anything; each frame is read once where the
    # frames fit in KEPT_FRAME_BYTES, and its plane is fitted once
    kept: list[Frame | None] = []
    planes: list[Plane | None] = []
    held = 0
    for pair in pairs:
        frame = read_frame(pair, request.depth_scale, search.intrinsics)
        planes.append(_check_frame(frame, search))
        held += _frame_bytes(frame)
        kept.append(frame if held <= KEPT_FRAME_BYTES else None)
    summary = PredictionSummary(request.out, len(pairs), 0)
    if search.intrinsics is None:
        summary.notes.append("warning: " + NO_SCALE.replace("intrinsics=", "--intrinsics"))
    summary.notes += found_beside(pairs, search.intrinsics is None, request.workspace_mask is None)
    outputs = [f"{p.name}{suffix}" for p in pairs for suffix in (".json", ".png")]
    table: list[dict[str, Any]] = []
    with (
        staged_folder(request.out, [*outputs, "grasps.csv"], request.force) as staging,
        one_blas_thread(),  # numpy's small products on one thread: the network has the cores
    ):
        bar = tqdm(pairs, desc="predicting", unit="image", disable=not progress)
        for pair, held_frame, plane in zip(bar, kept, planes, strict=True):
            frame = held_frame or read_frame(pair, request.depth_scale, search.intrinsics)
            note = summary.notes.append
            rows, _ = write_frame(staging, frame, predictor, request, search, note, plane=plane)
            table += [
                {"image": pair.name, **{k: r.get(k, "") for k in GRASPS_CSV_FIELDS[1:]}}
                for r in rows
            ]
        _write_csv(staging / "grasps.csv", table)
    summary.grasps = len(table)
    return summary
