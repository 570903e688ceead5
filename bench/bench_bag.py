"""A recorded ROS bag to grasp poses with one command, frames per second (the goal:
>= 10 frames/s on a 2-core CPU with the fastest backend).

    python bench/bench_bag.py --frames 40 --repeats 2
    python bench/bench_bag.py --ros 1 --model pretrained:real_ggcnn2_rgbd --modes threaded

The bag is written here with ``rosbags``: rendered tabletop scenes (pybullet, 640x480, a
RealSense D435-like colour camera, vertical field of view 42.5 deg, 0.5 m above the table)
with the ``active_stereo`` sensor's depth (holes included) as ``16UC1`` millimetres on an
``aligned_depth_to_color`` topic, ``bgr8`` colour and a ``CameraInfo`` per frame at 30 Hz.
Then ``pegg-predict MODEL --bag BAG --format poses --format graspnet --no-pictures`` runs in
this process (``pegg.cli.predict.main``) once per mode and repeat, the modes taking turns so
that a change in the machine's load touches each alike:

- ``serial``: ``--workers 0`` with numpy's BLAS at its default thread count (the stream's
  one-thread limit, ``pegg.threads.one_blas_thread``, swapped out): how streams ran before
  the worker threads and the limit;
- ``one-blas``: ``--workers 0`` with the limit;
- ``threaded``: the default (``--workers 2``, the limit).

Each run prints the stream's frames per second (its own line, from the first frame to the
last, the network's compilation for the frame's size included), the CPU time (user + system,
all threads) per frame of the stream, and the whole command's wall time and CPU (network
loading and conversion included), with the load average: on a machine others load the CPU
time says better than the wall time what a quiet one would reach. A first run imports what
the command needs and is not counted.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import pegg.streaming
from pegg.cli.predict import main as predict
from pegg.cpu import cpu_line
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


STAGES = {
    "read and decode the bag": ("pegg.sources.bag", "BagSource", "_matched"),
    "input sanity rules": ("pegg.inference.files.predictions", None, "frame_sanity"),
    "plane fit": ("pegg.inference.metric.grasps", None, "fit_plane"),
    "depth canvas (resample, holes)": ("pegg.inference.metric.grasps", None, "_depth_canvas"),
    "resampling (colour; depth in canvas)": ("pegg.inference.metric.grasps", None, "resample"),
    "normalise": ("pegg.inference.metric.grasps", None, "make_input"),
    "network": ("pegg.inference.metric.grasps", None, "run_passes"),
    "peaks (smoothing, detection)": ("pegg.inference.metric.grasps", None, "detect_outputs"),
    "object labels": ("pegg.inference.metric.grasps", None, "object_labels"),
    "jaw and executability checks": ("pegg.inference.metric.grasps", "_Pool", "check"),
    "slid candidates": ("pegg.inference.metric.grasps", None, "_slid"),
    "frame JSON": ("pegg.inference.files.predictions", None, "frame_record"),
    "poses and graspnet rows": ("pegg.streaming", None, "stream_outputs"),
    "graspnet NAME.npy": ("pegg.streaming", None, "save_graspnet"),
}
"""``--stages``: the functions timed (module, class or ``None``, name) per stage of a frame."""


@contextlib.contextmanager
def timed_stages(totals: dict[str, float]):
    """Add each stage's process CPU seconds (all threads) into ``totals`` while inside; the
    bag's generator is timed per ``next``. With worker threads the stages overlap and the
    figures mix, so ``--stages`` times the runs without them."""
    import importlib

    saved = []

    def timer(label, function):
        def timed(*args, **kwargs):
            start = time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                totals[label] = totals.get(label, 0.0) + time.process_time() - start

        return timed

    def timed_generator(label, function):
        def timed(*args, **kwargs):
            frames = function(*args, **kwargs)
            while True:
                start = time.process_time()
                try:
                    frame = next(frames)
                except StopIteration:
                    return
                finally:
                    totals[label] = totals.get(label, 0.0) + time.process_time() - start
                yield frame

        return timed

    for label, (module_name, owner_name, name) in STAGES.items():
        module = importlib.import_module(module_name)
        owner = getattr(module, owner_name) if owner_name else module
        function = getattr(owner, name)
        wrap = timed_generator if name == "_matched" else timer
        saved.append((owner, name, function))
        setattr(owner, name, wrap(label, function))
    try:
        yield
    finally:
        for owner, name, function in saved:
            setattr(owner, name, function)


MODES = {"serial": (0, False), "one-blas": (0, True), "threaded": (None, True)}
"""Each mode's ``--workers`` (``None``: the default) and whether the BLAS limit is on."""


def run_mode(
    command: list[str], mode: str, out: Path, stages: dict[str, float] | None = None
) -> dict[str, float]:
    """One ``pegg-predict`` run in ``mode``: the stream's frames/s and CPU s per frame, the
    command's wall and CPU seconds; ``stages``: CPU seconds per stage added into it."""
    workers, limit = MODES[mode]
    stream = pegg.streaming.predict_stream
    cpu_of_stream: list[float] = []

    def timed_stream(*args, **kwargs):  # the CPU time of the stream alone
        before = os.times()
        try:
            return stream(*args, **kwargs)
        finally:
            after = os.times()
            cpu_of_stream.append(after.user + after.system - before.user - before.system)

    pegg.streaming.predict_stream = timed_stream
    limiter = pegg.streaming.one_blas_thread
    if not limit:
        pegg.streaming.one_blas_thread = contextlib.nullcontext
    printed = io.StringIO()
    start, before = time.perf_counter(), os.times()
    try:
        timing = timed_stages(stages) if stages is not None else contextlib.nullcontext()
        with timing, contextlib.redirect_stdout(printed), contextlib.redirect_stderr(io.StringIO()):
            extra = [] if workers is None else ["--workers", str(workers)]
            predict([*command, *extra, "--out", str(out)])
    finally:
        pegg.streaming.predict_stream = stream
        pegg.streaming.one_blas_thread = limiter
    after = os.times()
    line = printed.getvalue().strip().splitlines()[-1]
    found = re.search(r"^(\d+) frame\(s\).*\(([\d.]+) frames/s\)", line)
    assert found, f"pegg-predict printed {line!r}"
    frames = int(found.group(1))
    return {
        "fps": float(found.group(2)),
        "cpu_per_frame": cpu_of_stream[0] / frames,
        "wall": time.perf_counter() - start,
        "cpu": after.user + after.system - before.user - before.system,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="pretrained:real_pegg_rgbd")
    parser.add_argument("--backend", default="openvino")
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--scenes", type=int, default=4)
    parser.add_argument("--ros", type=int, choices=(1, 2), default=2)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--precision", default="fp32", help="fp32 or bf16")
    parser.add_argument("--pictures", action="store_true", help="also write NAME.png per frame")
    parser.add_argument("--repeats", type=int, default=2, help="runs of each mode")
    parser.add_argument(
        "--modes", default=",".join(MODES), help=f"comma-separated, of {', '.join(MODES)}"
    )
    parser.add_argument(
        "--stages",
        action="store_true",
        help="also the CPU time of each stage of a frame, in the modes without worker threads",
    )
    args = parser.parse_args(argv)
    modes = args.modes.split(",")
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        parser.error(f"--modes {unknown[0]}: expected one of {', '.join(MODES)}")
    folder = Path(tempfile.mkdtemp(prefix="bench_bag_"))
    try:
        bag = folder / ("run.bag" if args.ros == 1 else "run")
        write_scene_bag(bag, args.ros, args.frames, rendered_scenes(args.scenes))
        command = [args.model, "--bag", str(bag), "--format", "poses", "--format", "graspnet"]
        command += ["--backend", args.backend, "--top-k", "5", "--max-opening", "8cm", "--quiet"]
        command += ["--precision", args.precision, *([] if args.pictures else ["--no-pictures"])]
        command += ["--threads", str(args.threads)] if args.threads else []
        print(cpu_line())
        print(f"pegg-predict {' '.join(command)} [--workers 0] --out OUT")
        run_mode([*command, "--frames", "2"], modes[0], folder / "warm-up")
        results: dict[str, list[dict[str, float]]] = {mode: [] for mode in modes}
        stages: dict[str, dict[str, float]] = {}
        for repeat in range(args.repeats):
            for mode in modes:
                out = folder / f"{mode}-{repeat}"
                timed = stages.setdefault(mode, {}) if args.stages and MODES[mode][0] == 0 else None
                result = run_mode([*command, "--frames", str(args.frames)], mode, out, timed)
                results[mode].append(result)
                per_frame_ms = 1000 * result["cpu_per_frame"]
                print(
                    f"{mode:9s} {result['fps']:5.1f} frames/s, {per_frame_ms:5.1f} ms CPU per "
                    f"frame; whole command {result['wall']:5.1f} s, "
                    f"{result['cpu']:5.1f} s CPU (load average {os.getloadavg()[0]:.1f} on "
                    f"{os.cpu_count()} cores)",
                    flush=True,
                )
        print(f"medians over {args.repeats} run(s) of {args.frames} frames:")
        for mode, runs in results.items():
            fps = np.median([r["fps"] for r in runs])
            cpu = np.median([r["cpu_per_frame"] for r in runs])
            print(f"  {mode:9s} {fps:5.1f} frames/s, {1000 * cpu:5.1f} ms CPU per frame")
        if stages:
            print("CPU ms per frame by stage (all threads; the mean over the runs):")
            print(f"  {'stage':36s}" + "".join(f"{mode:>10s}" for mode in stages))
            count = args.repeats * args.frames
            for label in STAGES:
                cells = "".join(
                    f"{1000 * t.get(label, 0.0) / count:10.1f}" for t in stages.values()
                )
                print(f"  {label:36s}{cells}")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
