"""The ranking variants of the checked metric path on the transfer sets, each scored by the
mask-only and the depth-rule plausibility (``pegg.plausibility``), side by side.

    python bench/transfer_ranking.py --data-dir data/transfer --scenes 10 \
        --networks real_grconvnet_rgbd real_pegg_rgbd

Rows: ``jaws``: the jaw check only, grasps spaced by ``min_distance`` input pixels (the path
before the executability checks); ``jaws_jaw_spacing``: the same spaced by the jaw width per
object; ``checks_w<W>``: the executability checks with ranking weight ``W``
(:func:`pegg.executability.ranking_score`; 0: the network's order among the executable),
without the fill; ``fill<N>``: the checks with up to ``N`` fill candidates a pass
(:data:`pegg.inference.metric.grasps.FILL`; ``_t<T>``: above quality ``T``); ``tiles_*``: the canvas
cut into tiles of the input size instead of one pass. The predictor's pass size and input
multiple apply, as in ``pegg-predict``; each row also prints the median merge stage a frame.
Each network runs once per frame and tiling (its maps are reused across the rows that share
them). The sets are ``pegg-transfer``'s (:func:`pegg.transfer.sets.ensure_set`).
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import numpy as np
import torch

from pegg.data.jacquard import jacquard_label_files
from pegg.data.scenes import read_scene_frame, read_set_camera
from pegg.executability import Checks
from pegg.inference import GraspPredictor
from pegg.inference.metric.grasps import predict_metric
from pegg.inference.metric.jaws import JawCheck
from pegg.plausibility import grasp_slots, plausibility_scores, plausible_grasps
from pegg.transfer.scoring import TOP
from pegg.transfer.sets import SETS, ensure_set

VARIANTS = {
    "jaws": {"checks": None, "separation_m": None},
    "jaws_jaw_spacing": {"checks": None},
    "checks_w0": {"ranking_weight": 0.0, "fill": 0},
    "checks_w0.1": {"ranking_weight": 0.1, "fill": 0},
    "checks_w0.5": {"ranking_weight": 0.5, "fill": 0},
    "fill20": {"fill": 20},
    "fill40": {"fill": 40},
    "fill80": {"fill": 80},
    "fill40_t0.2": {"fill": 40, "fill_threshold": 0.2},
    "tiles_fill0": {"pass_pixels": 1, "fill": 0},
    "tiles_fill40": {"pass_pixels": 1, "fill": 40},
}
"""The rows (``predict_metric`` settings beside both checks at their defaults)."""
DEFAULT_VARIANTS = ("jaws", "jaws_jaw_spacing", "checks_w0", "checks_w0.1")
"""The rows run unless ``--variants`` says otherwise."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data-dir", type=Path, default=Path("data/transfer"))
    parser.add_argument("--scenes", type=int, default=10)
    parser.add_argument("--networks", nargs="+", default=["real_grconvnet_rgbd"])
    parser.add_argument("--sets", nargs="+", default=list(SETS))
    parser.add_argument("--variants", nargs="+", default=list(DEFAULT_VARIANTS), choices=VARIANTS)
    args = parser.parse_args()
    torch.set_num_threads(1)
    frames = []
    for name in args.sets:
        entry = ensure_set(name, args.data_dir, args.scenes, progress=False)
        camera = read_set_camera(entry.root)
        frames += [read_scene_frame(label, camera) for label in jacquard_label_files(entry.root)]
    print(f"{len(frames)} frames of {len(args.sets)} sets")
    for network in args.networks:
        predictor = GraspPredictor(f"pretrained:{network}")
        cache: dict[str, object] = {}

        def maps(x, predictor=predictor, cache=cache):
            key = hashlib.sha1(np.ascontiguousarray(x).tobytes()).hexdigest()
            if key not in cache:
                cache[key] = predictor.maps(x)
            return cache[key]

        options = {key: v for key, v in predictor.detection.items() if key != "k"}
        for variant in args.variants:
            settings = VARIANTS[variant]
            slots = {"mask": [], "depth": []}
            merge = []
            for frame in frames:
                run = {
                    "jaws": JawCheck(),
                    "checks": Checks(),
                    "multiple": predictor.input_multiple,
                    "pass_pixels": predictor.pass_pixels,
                    **settings,
                }
                found = predict_metric(
                    maps,
                    predictor.modality,
                    predictor.input_size,
                    predictor.scale,
                    frame.rgb,
                    frame.depth,
                    frame.camera,
                    k=TOP,
                    holes=predictor.holes,
                    **options,
                    **run,
                )
                merge.append(found.timings["merge"])
                found = found.grasps
                truth = frame.truth
                for rule, cameras in (("mask", None), ("depth", [frame.camera])):
                    slots[rule].append(
                        plausible_grasps(
                            *grasp_slots([found], TOP),
                            truth.mask[None],
                            truth.depth[None],
                            truth.fx,
                            cameras=cameras,
                        )[0]
                    )
            scores = {rule: plausibility_scores(np.stack(s), TOP) for rule, s in slots.items()}
            cells = "  ".join(
                f"{rule}: top-1 {100 * v['top1_plausible']:.1f} % top-5 share "
                f"{100 * v[f'top{TOP}_plausible_share']:.1f} %"
                for rule, v in scores.items()
            )
            print(
                f"{network:22s} {variant:18s} {cells}  merge {1e3 * np.median(merge):.0f} ms",
                flush=True,
            )


if __name__ == "__main__":
    main()
