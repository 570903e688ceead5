"""What the input sanity rules (``pegg.sanity``) cost on a good 1280x720 frame, and what they say
on the user mistakes they are for.

Renders one cluttered table from 55 cm (``pegg.world``, the stereo sensor model's depth), times
each rule and the whole :func:`pegg.sanity.check_frame` (median of ``--repeats`` calls, after
one warm-up) and prints the line each mistake gives::

    python bench/bench_sanity.py [--repeats 200] [--size 1280x720]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

from pegg.sanity import RULES, check_frame
from pegg.world import TabletopWorld, sense
from pegg.world.camera import RENDERER_AXIS_SHIFT, Light, RenderCamera, look_at_view_matrix

LIGHT = Light((0.3, 0.2, 0.93), (1.0, 1.0, 1.0), 2.0, 0.5, 0.5, 0.1, False)


def median_ms(call, repeats: int) -> float:
    call()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT of the frame")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    render_camera = RenderCamera.from_fov(width, height, 58.0, 0.55)
    with TabletopWorld() as world:
        world.render_scene(
            np.random.default_rng(3), render_camera, 5, "mixed", "cluttered", (0.3, 0.0)
        )
        frame = world.render(render_camera, render_camera.view_matrix(), LIGHT)
        side = world.render(
            render_camera, look_at_view_matrix([0.04, 0, 0.55], [0.04, 0, 0], [0, 1, 0]), LIGHT
        )
    camera = render_camera.pinhole.shifted(*RENDERER_AXIS_SHIFT)
    rgb = frame.rgb
    depth = sense("stereo", frame.depth, camera.fx, np.random.default_rng(0), rgb)
    print(f"a good {width}x{height} frame (stereo depth), median of {args.repeats} calls:")
    for name, rule in RULES.items():
        cost = median_ms(lambda rule=rule: rule(rgb, depth, camera), args.repeats)
        print(f"  {name:<16} {cost:.3f} ms")
    total = median_ms(lambda: check_frame(rgb, depth, camera), args.repeats)
    print(f"  {'check_frame':<16} {total:.3f} ms; lines: {check_frame(rgb, depth, camera)}")
    swapped = replace(camera, cx=camera.cy, cy=camera.cx)
    mistakes = {
        "depth scale 0.01 for millimetres": (rgb, depth * 10, camera),
        "metre depth read as millimetres": (rgb, depth * 0.001, camera),
        "cx and cy swapped": (rgb, depth, swapped),
        "intrinsics of a half-size image": (
            rgb,
            depth,
            replace(camera, fx=camera.fx / 2, fy=camera.fy / 2, cx=camera.cx / 2, cy=camera.cy / 2),
        ),
        "depth of a camera 4 cm aside": (rgb, side.depth, camera),
    }
    for mistake, (c, d, k) in mistakes.items():
        print(f"{mistake}:")
        for line in check_frame(c, d, k) or ["(no line)"]:
            print(f"  {line}")


if __name__ == "__main__":
    main()
