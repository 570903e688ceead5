"""One tabletop scene seen by two top-down cameras at different heights and focal lengths, written
as a user's files (``color.png``, 16-bit millimetre ``depth.png``, ``intrinsics.json``), and the
grasps of ``pegg-predict`` on them in world metres (the two-camera goal: within 5 mm)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np

from pegg.world import TabletopWorld
from pegg.world.camera import RENDERER_AXIS_SHIFT, Light, RenderCamera

LIGHT = Light((0.3, 0.2, 0.93), (1.0, 1.0, 1.0), 2.0, 0.5, 0.5, 0.1, False)
CAMERAS = {  # name: (height above the table m, vertical field of view deg)
    "near": (0.4, 55.0),
    "far": (0.8, 40.0),
}
SIZE = (640, 480)


def render_two_cameras(root: Path, seed: int = 0, n_objects: int = 4) -> dict[str, Path]:
    """Render one scene (objects laid out inside the near camera's view, the table wide enough
    for the far one) from both cameras into ``root/<name>/``; the folders by name."""
    width, height = SIZE
    cameras = {
        name: RenderCamera.from_fov(width, height, fov, h) for name, (h, fov) in CAMERAS.items()
    }
    folders = {}
    with TabletopWorld() as world:
        # a tilted layout camera widens the table (render_scene's margin) around the near view
        world.render_scene(
            np.random.default_rng(seed), cameras["near"], n_objects, "mixed", "plain", (0.3, 0.0)
        )
        for name, camera in cameras.items():
            frame = world.render(camera, camera.view_matrix(), LIGHT)
            folder = root / name
            folder.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(folder / "color.png"), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
            millimetres = np.clip(np.round(frame.depth * 1000), 0, 65535).astype(np.uint16)
            cv2.imwrite(str(folder / "depth.png"), millimetres)
            pinhole = camera.pinhole.shifted(*RENDERER_AXIS_SHIFT)
            (folder / "intrinsics.json").write_text(json.dumps(pinhole.to_json()))
            folders[name] = folder
    return folders


def world_grasps(rows: list[dict[str, str]], name: str) -> np.ndarray:
    """``(N, 5)`` world ``x, y, z`` (metres), ``opening_m`` and the angle (rad) of a
    ``grasps.csv``'s rows of the top-down camera ``name`` (camera x = world x, y = -world y,
    z = height - world z)."""
    h = CAMERAS[name][0]
    return np.array(
        [
            [
                float(r["x_m"]),
                -float(r["y_m"]),
                h - float(r["z_m"]),
                float(r["opening_m"]),
                math.radians(float(r["angle_deg"])),
            ]
            for r in rows
        ]
    ).reshape(-1, 5)


def match(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each grasp of ``a`` (rows of :func:`world_grasps`) the nearest centre of ``b``: the
    centre distances and the opening differences, metres."""
    gaps = np.linalg.norm(a[:, None, :3] - b[None, :, :3], axis=2)
    nearest = gaps.argmin(axis=1)
    return gaps[np.arange(len(a)), nearest], np.abs(a[:, 3] - b[nearest, 3])
