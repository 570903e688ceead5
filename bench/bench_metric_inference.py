"""Metric-scale tiled prediction on a 1280x720 RGB-D frame, stage by stage, beside the centred
crop of the same frame, per backend and precision (the goal: >= 20 Hz with OpenVINO
bf16).

    python bench/bench_metric_inference.py --repeats 30
    python bench/bench_metric_inference.py --ckpt pretrained:sim_pegg_rgbd --runs openvino:bf16

The frame is one rendered tabletop scene (pybullet, 1280x720, vertical field of view 42.5 deg:
a RealSense D435-like colour camera, ``fx`` 920 px, 0.45 m above the table) with the
``active_stereo`` sensor's depth (holes included). Stages of the tiled path
(:data:`pegg.inference.metric.grasps.METRIC_STAGES`): ``plane`` (hole filling and the plane fit),
``resample``, ``tiles`` (cut and normalised), ``network`` (the tiles as one batch), ``merge``
(decoding, back to frame pixels and metres, the jaw check, suppression); ``tiled`` runs with
the jaw check (the default, ``pegg.inference.metric.jaws``) and ``tiled_nojaw`` without it, so the
difference of their ``merge`` is the check's cost. The centred crop's stages are
:data:`pegg.inference.PREDICTION_STAGES`. Runs are interleaved (every repeat times every run
once) so that a loaded CPU slows them alike; medians and the 10th-90th percentile spread of
the whole frame's time are printed.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

from pegg.inference import GraspPredictor
from pegg.inference.metric.grasps import METRIC_STAGES
from pegg.inference.predictor import PREDICTION_STAGES, ScaleWarning
from pegg.world import TabletopWorld
from pegg.world.camera import RENDERER_AXIS_SHIFT, RenderCamera
from pegg.world.sensor import sense

RUNS = ("torch:fp32", "openvino:fp32", "openvino:bf16")
WIDTH, HEIGHT, FOV_Y_DEG, CAMERA_M = 1280, 720, 42.5, 0.45


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", default="pretrained:sim_pegg_rgbd", help="checkpoint")
    parser.add_argument("--runs", nargs="+", default=list(RUNS), help="backend:precision pairs")
    parser.add_argument("--repeats", type=int, default=20, help="timed frames per run")
    parser.add_argument("--threads", type=int, default=None, help="CPU threads of the runtimes")
    parser.add_argument("--top-k", type=int, default=5)
    parser.add_argument("--out", type=Path, help="also write the results as JSON")
    return parser.parse_args(argv)


def rendered_frame(seed: int = 0, camera_m: float = CAMERA_M):
    """``(rgb, depth, camera)``: a 1280x720 tabletop scene seen from ``camera_m`` metres,
    active-stereo depth (metres; holes 0)."""
    camera = RenderCamera.from_fov(WIDTH, HEIGHT, FOV_Y_DEG, camera_m)
    rng = np.random.default_rng(seed)
    with TabletopWorld() as world:
        scene = world.render_scene(rng, camera, 6, "mixed", "cluttered")
    pinhole = camera.pinhole.shifted(*RENDERER_AXIS_SHIFT)
    depth = sense("active_stereo", scene.depth, pinhole.fx, rng, scene.rgb)
    return scene.rgb, depth, pinhole


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q))


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    rgb, depth, camera = rendered_frame()
    holes = float((depth <= 0).mean())
    print(
        f"frame {WIDTH}x{HEIGHT}, fx {camera.fx:.0f} px, table {CAMERA_M} m away, "
        f"{100 * holes:.1f} % depth holes; {args.ckpt}; top-{args.top_k}"
    )
    predictors = {}
    for run in args.runs:
        backend, precision = run.split(":")
        predictors[run] = GraspPredictor(
            args.ckpt,
            backend=backend,
            precision=precision,
            threads=args.threads,
            k=args.top_k,
            colour_order="rgb",
        )
    paths = {("tiled", r): p for r, p in predictors.items()}
    paths |= {("tiled_nojaw", r): p for r, p in predictors.items()}
    paths |= {("crop", r): p for r, p in predictors.items()}
    times: dict = {key: {"total": [], "stages": []} for key in paths}
    warnings.simplefilter("ignore", ScaleWarning)
    for repeat in range(args.repeats + 2):
        for (path, run), predictor in paths.items():
            t0 = time.perf_counter()
            if path.startswith("tiled"):
                result = predictor.predict(rgb, depth, intrinsics=camera, jaws=path == "tiled")
            else:
                result = predictor.predict(rgb, depth)
            total = time.perf_counter() - t0
            if repeat >= 2:  # two warm-up frames
                times[(path, run)]["total"].append(total)
                times[(path, run)]["stages"].append(result.timings)
    tiled = predictors[args.runs[0]].predict_metric(rgb, depth, camera)
    print(
        f"tiled path: {len(tiled.tiling.starts)} tiles of {tiled.tiling.size} px, factor "
        f"{tiled.tiling.factor:.3f} (frame {1000 * tiled.frame_m_per_px:.2f} mm/px, network "
        f"{1000 * tiled.scale.m_per_px:.2f}); {len(tiled.grasps)} grasp(s)"
    )
    results = []
    for (path, run), measured in times.items():
        stages = METRIC_STAGES if path.startswith("tiled") else PREDICTION_STAGES
        median = float(np.median(measured["total"]))
        per_stage = {s: 1000 * float(np.median([t[s] for t in measured["stages"]])) for s in stages}
        row = {
            "path": path,
            "run": run,
            "hz": 1 / median,
            "ms": 1000 * median,
            "ms_p10": 1000 * percentile(measured["total"], 10),
            "ms_p90": 1000 * percentile(measured["total"], 90),
            "stages_ms": per_stage,
        }
        results.append(row)
        shown = "  ".join(f"{s} {v:.1f}" for s, v in per_stage.items())
        print(
            f"{path:11s} {run:15s} {row['hz']:6.1f} Hz  {row['ms']:6.1f} ms "
            f"(p10-p90 {row['ms_p10']:.1f}-{row['ms_p90']:.1f})  | {shown}"
        )
    if args.out:
        args.out.write_text(json.dumps({"results": results, "holes": holes}, indent=2) + "\n")
    assert all(math.isfinite(r["hz"]) for r in results)


if __name__ == "__main__":
    main()
