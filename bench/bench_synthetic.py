"""Scenes per second of the synthetic dataset generator (``pegg-synth``), end to end and by stage.

End to end is :func:`pegg.data.synthetic.generate_dataset` into a temporary folder (render with
pybullet's CPU TinyRenderer, settle, stereo depth, grasp labels, files). The stage timings come
from a second pass over the same scenes: render (physics + image), stereo depth, labels and
writing the files.

    python bench/bench_synthetic.py [--sizes 480 1024] [--scenes 5] [--cornell]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from pegg.data.synthetic import generate_dataset
from pegg.data.synthetic.generator import format_camera, scene_rng
from pegg.data.synthetic.writers import make_writer
from pegg.labeller import sample_grasps
from pegg.world import TabletopWorld, stereo_depth


def end_to_end(fmt: str, size: int, scenes: int) -> float:
    """Scenes per second of ``generate_dataset`` for ``scenes`` scenes."""
    with tempfile.TemporaryDirectory() as tmp:
        report = generate_dataset(fmt, Path(tmp), scenes, seed=0, size=size, progress=False)
    return report.scenes_written / report.seconds


def stages(fmt: str, size: int, scenes: int) -> dict[str, float]:
    """Mean seconds per scene of each stage (first attempt of each scene)."""
    camera = format_camera(fmt, size)
    totals = dict.fromkeys(("render", "stereo", "labels", "write"), 0.0)
    fx = camera.pinhole.fx
    with tempfile.TemporaryDirectory() as tmp, TabletopWorld() as world:
        writer = make_writer(fmt, Path(tmp), camera)
        for index in range(scenes):
            rng = scene_rng(0, index, 0)
            t0 = time.perf_counter()
            scene = world.render_scene(rng, camera, int(rng.integers(1, 4)), "mixed", "cluttered")
            t1 = time.perf_counter()
            stereo = stereo_depth(scene.depth, fx, rng)
            t2 = time.perf_counter()
            labels = sample_grasps(scene.depth, scene.labels, camera.height_m, fx, rng)
            t3 = time.perf_counter()
            writer.write(index, scene, stereo, labels)
            t4 = time.perf_counter()
            for key, dt in zip(totals, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
                totals[key] += dt
    return {key: value / scenes for key, value in totals.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[480, 1024])
    parser.add_argument("--scenes", type=int, default=5)
    parser.add_argument("--cornell", action="store_true", help="also time Cornell (640x480)")
    args = parser.parse_args()
    runs = [("jacquard", s) for s in args.sizes] + ([("cornell", 640)] if args.cornell else [])
    print(f"{'format':9s} {'size':>9s} {'scenes/s':>9s}   ms/scene: render stereo labels write")
    for fmt, size in runs:
        rate = end_to_end(fmt, size, args.scenes)
        ms = {k: 1000 * v for k, v in stages(fmt, size, args.scenes).items()}
        label = f"{size}x{size}" if fmt == "jacquard" else "640x480"
        print(
            f"{fmt:9s} {label:>9s} {rate:9.2f}   "
            f"{ms['render']:6.0f} {ms['stereo']:6.0f} {ms['labels']:6.0f} {ms['write']:5.0f}"
        )


if __name__ == "__main__":
    main()
