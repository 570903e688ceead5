"""A recorded ROS bag to grasp poses with one command, frames per second (issue 29's goal:
>= 10 frames/s on a 2-core CPU with the fastest backend).

    python bench/bench_bag.py --frames 60 --backend openvino
    python bench/bench_bag.py --ros 1 --model pretrained:real_ggcnn2_rgbd --pictures

The bag is written here with ``rosbags``: rendered tabletop scenes (pybullet, 640x480, a
RealSense D435-like colour camera, vertical field of view 42.5 deg, 0.5 m above the table)
with the ``active_stereo`` sensor's depth (holes included) as ``16UC1`` millimetres on an
``aligned_depth_to_color`` topic, ``bgr8`` colour and a ``CameraInfo`` per frame at 30 Hz.
Then ``pegg-predict MODEL --bag BAG --format poses --format graspnet --no-pictures`` runs in
this process (``pegg.cli.predict.main``), on one frame (twice) and on all: its own
frames-per-second line is printed, with the wall time of the whole command (network loading
included) and the CPU time per frame beyond the one-frame run's (on a machine others load, the
CPU time says what a quiet one would reach better than the wall time).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pegg.cli.predict import main as predict
from pegg.world import TabletopWorld
from pegg.world.camera import RENDERER_AXIS_SHIFT, RenderCamera
from pegg.world.sensor import sense

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from ros_messages import camera_info, image, typestore, write_bag  # noqa: E402

WIDTH, HEIGHT, FOV_Y_DEG, CAMERA_M = 640, 480, 42.5, 0.5
PERIOD_NS = 33_333_333


def rendered_scenes(count: int, seed: int = 0):
    """``count`` ``(rgb, depth_mm, camera)`` tabletop scenes, active-stereo depth."""
    camera = RenderCamera.from_fov(WIDTH, HEIGHT, FOV_Y_DEG, CAMERA_M)
    pinhole = camera.pinhole.shifted(*RENDERER_AXIS_SHIFT)
    rng = np.random.default_rng(seed)
    scenes = []
    with TabletopWorld() as world:
        for _ in range(count):
            scene = world.render_scene(rng, camera, 5, "mixed", "cluttered")
            depth = sense("active_stereo", scene.depth, pinhole.fx, rng, scene.rgb)
            millimetres = np.clip(np.round(depth * 1000), 0, 65535).astype(np.uint16)
            scenes.append((scene.rgb, millimetres, pinhole))
    return scenes


def write_scene_bag(path: Path, ros: int, frames: int, scenes: list) -> None:
    types = typestore(ros).types
    messages = []
    for i in range(frames):
        rgb, millimetres, camera = scenes[i % len(scenes)]
        stamp = 10**18 + i * PERIOD_NS
        frame_id = "camera_color_optical_frame"
        messages += [
            ("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo", stamp,
             camera_info(types, camera, stamp)),
            ("/camera/color/image_raw", "sensor_msgs/msg/Image", stamp,
             image(types, rgb[..., ::-1], "bgr8", stamp, frame_id)),
            ("/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image", stamp,
             image(types, millimetres, "16UC1", stamp, frame_id)),
        ]  # fmt: skip
    write_bag(path, ros, messages)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="pretrained:real_pegg_rgbd")
    parser.add_argument("--backend", default="openvino")
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--scenes", type=int, default=4)
    parser.add_argument("--ros", type=int, choices=(1, 2), default=2)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--precision", default="fp32", help="fp32 or bf16")
    parser.add_argument("--pictures", action="store_true", help="also write NAME.png per frame")
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix="bench_bag_"))
    try:
        bag = folder / ("run.bag" if args.ros == 1 else "run")
        write_scene_bag(bag, args.ros, args.frames, rendered_scenes(args.scenes))
        command = [args.model, "--bag", str(bag), "--format", "poses", "--format", "graspnet"]
        command += ["--backend", args.backend, "--top-k", "5", "--max-opening", "8cm", "--quiet"]
        command += ["--precision", args.precision, *([] if args.pictures else ["--no-pictures"])]
        command += ["--threads", str(args.threads)] if args.threads else []
        print(f"pegg-predict {' '.join(command)} --out OUT")
        cpu = {}
        # a first run imports what the command needs; then the one-frame run's CPU time is
        # the fixed cost (loading the network) of the run on all frames
        for run, frames in enumerate((1, 1, args.frames)):
            start, before = time.perf_counter(), os.times()
            out = folder / f"out{run}"
            predict([*command, "--frames", str(frames), "--out", str(out)])
            after = os.times()
            cpu[frames] = after.user + after.system - before.user - before.system
            wall = time.perf_counter() - start
        per_frame = (cpu[args.frames] - cpu[1]) / (args.frames - 1)
        print(
            f"whole command {wall:.1f} s for {args.frames} frames; CPU {per_frame:.3f} s per "
            f"frame beyond a fixed {cpu[1]:.1f} s (load average {os.getloadavg()[0]:.1f} on "
            f"{os.cpu_count()} cores)"
        )
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
