"""Grasps on a stream of frames (a bag, a live camera, files), written as each frame arrives.

:func:`predict_stream` runs the predictor of a :class:`~pegg.inference.files.predictions.
PredictionRequest` on every :class:`~pegg.sources.frame.CameraFrame` of a source and writes
into the output folder, frame by frame: ``NAME.json`` and ``NAME.png`` (as ``pegg-predict``
writes them for files: :func:`~pegg.inference.files.predictions.write_frame`; the picture is
optional), with ``graspnet``
``NAME.npy`` (graspnetAPI's ``GraspGroup`` array, :mod:`pegg.outputs`); at the end (also
after Ctrl-C or an error) ``grasps.csv`` and, with ``poses``, ``poses.json`` (every grasp's
``PoseStamped``-shaped pose in the camera's ``frame_id``, with the frame's name and stamp).
A stream is not staged: a live camera has no end to wait for, so what was written stays
(an error at the first frame leaves nothing); Ctrl-C ends a stream as its last frame does
(the files above are written, with a note).

Frames are read ahead on a reader thread and predicted on worker threads
(:func:`pegg.threads.in_order`), then written in their order on the calling thread, so the
files are those of one frame after another; frames still being predicted when the stream
stops are dropped. numpy's BLAS runs one thread meanwhile
(:func:`pegg.threads.one_blas_thread`).
"""

from __future__ import annotations

import csv
import json
import shutil
import time
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from pegg.inference.errors import InputError
from pegg.inference.files.predictions import (
    FrameSearch,
    PredictionRequest,
    PredictionSummary,
    predict_frame,
    read_workspace_mask,
    request_predictor,
    write_frame,
)
from pegg.inference.files.records import GRASPS_CSV_FIELDS
from pegg.inference.predictor import GraspPredictor
from pegg.inference.result import Prediction
from pegg.outputs import APPROACHES, grasp_poses, graspnet_array, pose_messages, save_graspnet
from pegg.sources.frame import CameraFrame
from pegg.threads import in_order, one_blas_thread

__all__ = ["STREAM_FORMATS", "WORKERS", "StreamSummary", "predict_stream", "stream_outputs"]

STREAM_FORMATS = ("graspnet", "poses")
"""Outputs besides each frame's JSON and picture and ``grasps.csv``."""
WORKERS = 2
"""Frames a stream predicts at once on threads by default: on two cores, one frame's network
pass beside another's pre- and post-processing."""


@dataclass
class StreamSummary(PredictionSummary):
    """:class:`PredictionSummary` of a stream, with its ``seconds`` of wall time (frames per
    second: ``frames / seconds``)."""

    seconds: float = 0.0


def _out_folder(out: Path, force: bool) -> bool:
    """Make the output folder (refusing a file, or a folder with files unless ``force``);
    whether it was made here."""
    made = not out.exists()
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file; give a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise InputError(f"--out {out}: not empty; give a new folder or --force")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InputError(f"--out {out}: cannot create it ({error.strerror})") from None
    return made


def stream_outputs(
    frame: CameraFrame,
    rows: list[dict[str, Any]],
    result: Any,
    formats: tuple[str, ...],
    approach: str,
) -> tuple[np.ndarray | None, list[dict[str, Any]]]:
    """A frame's graspnetAPI array (with ``graspnet``) and pose dicts (with ``poses``), in
    the camera frame; the approach is the optical axis or (``normal``) the table's normal."""
    if not formats or frame.camera is None or frame.depth is None:
        return None, []
    normal = None
    if approach == "normal" and result.metric is not None:
        normal = np.asarray(result.plane.normal, dtype=np.float64)
    poses = grasp_poses(rows, frame.camera, normal)
    array = graspnet_array(rows, poses) if "graspnet" in formats else None
    messages = pose_messages(rows, poses, frame.frame_id, frame.stamp_ns)
    return array, [{"image": frame.name, **m} for m in messages] if "poses" in formats else []


def _check_settings(formats: tuple[str, ...], approach: str) -> None:
    unknown = [f for f in formats if f not in STREAM_FORMATS]
    if unknown:
        raise InputError(f"--format {unknown[0]}: expected one of {', '.join(STREAM_FORMATS)}")
    if approach not in APPROACHES:
        raise InputError(f"--approach {approach}: expected one of {', '.join(APPROACHES)}")


def _check_frame(
    frame: CameraFrame,
    formats: tuple[str, ...],
    predictor: GraspPredictor,
    request: PredictionRequest,
) -> None:
    """Refuse a frame without a camera where the settings need one, and a network without
    a training scale where the frame has one."""
    metric = request.max_opening is not None and request.max_opening.metric
    needs = [f"--format {f}" for f in formats] + ["--max-opening in metres"] * metric
    region = {"--roi": request.roi, "--workspace-mask": request.workspace_mask}
    needs += [flag for flag, value in region.items() if value is not None]
    needs += ["--depth-input height"] * (request.depth_input != "depth")
    if frame.camera is None and needs:
        raise InputError(
            f"{frame.name}: {needs[0]} needs the camera's intrinsics (a CameraInfo topic, the "
            "device, or --intrinsics FILE)"
        )
    if frame.camera is not None and predictor.scale is None:
        raise InputError(
            f"{predictor.source}: records no training scale (metres per input pixel), which "
            "metric-scale prediction needs; give --scale M_PER_PX"
        )


def predict_stream(
    source: Iterable[CameraFrame],
    request: PredictionRequest,
    formats: tuple[str, ...] = (),
    approach: str = "camera",
    progress: bool = True,
    total: int | None = None,
    predictor: GraspPredictor | None = None,
    pictures: bool = True,
    workers: int = WORKERS,
) -> StreamSummary:
    """Predict and write every frame of ``source`` (module docstring) with the settings of
    ``request`` (its ``inputs``, ``depth`` and ``intrinsics`` are the source's business and
    unused); ``formats``: of :data:`STREAM_FORMATS`; ``total``: the number of frames for the
    progress bar, where known; ``predictor``: one already built for ``request``;
    ``pictures``: write each frame's picture; ``workers``: frames predicted at once on
    threads while the next ones are read (:func:`pegg.threads.in_order`; 0: all in this
    thread, one frame after another). The outputs are the same whatever ``workers``: frames
    are written in order, on this thread. Why a frame gave fewer than ``top_k`` grasps is
    worked out for the first such frame only (a note), the others are counted."""
    _check_settings(formats, approach)
    if workers < 0:
        raise InputError(f"--workers {workers}: expected 0 or more threads")
    request = replace(request, inputs=(), depth=())
    # the source gives each frame its camera: check the settings as if intrinsics were given
    replace(request, intrinsics=request.intrinsics or Path("the source's camera")).check()
    predictor = predictor or request_predictor(request)
    made = _out_folder(request.out, request.force)
    shared_mask = read_workspace_mask(request.workspace_mask) if request.workspace_mask else None
    summary = StreamSummary(request.out, 0, 0)
    table: list[dict[str, Any]] = []
    poses: list[dict[str, Any]] = []
    short = 0

    def search_of(frame: CameraFrame) -> FrameSearch:
        mask = shared_mask if shared_mask is not None else frame.mask
        return FrameSearch(None, request.roi, mask if frame.camera is not None else None)

    def predicted(frame: CameraFrame) -> Prediction:
        _check_frame(frame, formats, predictor, request)
        return predict_frame(frame.as_frame(), predictor, request, search_of(frame))

    start = time.perf_counter()
    bar = tqdm(total=total, desc="predicting", unit="frame", disable=not progress)
    results = in_order(source, predicted, workers)
    ended = False
    try:
        with one_blas_thread():
            for frame, prediction in results:
                explain = summary.notes.append if not short else None
                rows, result = write_frame(
                    request.out,
                    frame.as_frame(),
                    predictor,
                    request,
                    search_of(frame),
                    explain,
                    pictures,
                    result=prediction,
                )
                short += len(rows) < request.top_k
                array, messages = stream_outputs(frame, rows, result, formats, approach)
                if array is not None:
                    save_graspnet(request.out / f"{frame.name}.npy", array)
                poses += messages
                table += [
                    {"image": frame.name, **{k: r.get(k, "") for k in GRASPS_CSV_FIELDS[1:]}}
                    for r in rows
                ]
                summary.frames += 1
                bar.update()
        ended = True
    except KeyboardInterrupt:  # how a live camera's stream ends
        summary.notes.append(f"note: stopped by Ctrl-C after {summary.frames} frame(s)")
        ended = True
    finally:
        results.close()  # the reader and the workers stop; frames not written are dropped
        bar.close()
        summary.seconds = time.perf_counter() - start
        if not ended and summary.frames == 0:  # refused at the first frame: nothing stays
            if made:
                shutil.rmtree(request.out, ignore_errors=True)
        else:
            summary.grasps = len(table)
            if short > 1:
                summary.notes.append(
                    f"note: {short} of {summary.frames} frame(s) gave fewer than --top-k "
                    f"{request.top_k} grasps (the first one's reasons above)"
                )
            with open(request.out / "grasps.csv", "w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=GRASPS_CSV_FIELDS)
                writer.writeheader()
                writer.writerows(table)
            if "poses" in formats:
                (request.out / "poses.json").write_text(json.dumps(poses, indent=1) + "\n")
    return summary
