"""A PNG grid of synthetic scenes with their grasp labels drawn, to check the labels by eye.

Each scene shows two tiles: the RGB image and the sensor depth (holes black), both with
grasp rectangles whose opening edges are green and whose jaws are red.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from pegg.data.synthetic.generator import LabelledScene, Views, format_camera, make_scene
from pegg.geometry import scale_rectangles
from pegg.gripper import Gripper
from pegg.labeller import Sampling
from pegg.world import SceneStyle, TabletopWorld

OPENING_COLOUR = (40, 220, 40)  # RGB
JAW_COLOUR = (235, 30, 30)


def _draw(tile: np.ndarray, rects: np.ndarray) -> None:
    """Draw rectangles (N, 4, 2) (row, col) in place: edges 0-1 / 2-3 opening, 1-2 / 3-0 jaws."""
    for rect in rects:
        pts = np.round(rect[:, ::-1] * 16).astype(np.int32)  # (x, y), 4 fractional bits
        for a, b, colour, thickness in (
            (0, 1, OPENING_COLOUR, 1),
            (2, 3, OPENING_COLOUR, 1),
            (1, 2, JAW_COLOUR, 2),
            (3, 0, JAW_COLOUR, 2),
        ):
            cv2.line(tile, tuple(pts[a]), tuple(pts[b]), colour, thickness, cv2.LINE_AA, shift=4)


def _depth_colour(depth: np.ndarray) -> np.ndarray:
    valid = depth > 0
    lo, hi = (depth[valid].min(), np.percentile(depth[valid], 99.9)) if valid.any() else (0, 1)
    scaled = np.clip((hi - depth) / max(hi - lo, 1e-6), 0, 1)
    colour = cv2.applyColorMap((scaled * 255).astype(np.uint8), cv2.COLORMAP_VIRIDIS)[..., ::-1]
    colour[~valid] = 0
    return colour


def scene_tiles(sample: LabelledScene, tile_width: int = 320, per_object: int = 5) -> np.ndarray:
    """RGB and depth tiles of one scene side by side (H, 2 * tile_width, 3) uint8 RGB, with up
    to ``per_object`` of each object's best grasps."""
    h, w = sample.scene.depth.shape
    factor = tile_width / w
    size = (tile_width, int(round(h * factor)))
    keep = (
        np.concatenate(
            [
                np.nonzero(sample.labels.objects == k)[0][:per_object]
                for k in np.unique(sample.labels.objects)
            ]
        )
        if len(sample.labels.objects)
        else np.zeros(0, int)
    )
    rects = scale_rectangles(sample.labels.positives.rectangles()[keep], factor)
    tiles = []
    for image in (sample.scene.rgb, _depth_colour(sample.stereo)):
        tile = cv2.resize(image, size, interpolation=cv2.INTER_AREA).copy()
        _draw(tile, rects)
        tiles.append(tile)
    return np.hstack(tiles)


def preview_grid(
    samples: list[LabelledScene], columns: int = 2, tile_width: int = 320
) -> np.ndarray:
    """Scenes laid out ``columns`` per row with a 4-pixel white gutter, (H, W, 3) uint8 RGB."""
    pairs = [scene_tiles(s, tile_width) for s in samples]
    blank = np.full_like(pairs[0], 255)
    pairs += [blank] * (-len(pairs) % columns)
    gutter_v = np.full((pairs[0].shape[0], 4, 3), 255, np.uint8)
    rows = []
    for r in range(0, len(pairs), columns):
        cells = []
        for pair in pairs[r : r + columns]:
            cells += [pair, gutter_v]
        rows.append(np.hstack(cells[:-1]))
        rows.append(np.full((4, rows[-1].shape[1], 3), 255, np.uint8))
    return np.vstack(rows[:-1])


def write_preview(
    path: str | Path,
    fmt: str = "jacquard",
    scenes: int = 6,
    seed: int = 0,
    size: int = 1024,
    objects: tuple[int, int] = (1, 3),
    background: str = "cluttered",
    object_set: str = "mixed",
    views: Views | None = None,
    sampling: Sampling | None = None,
    gripper: Gripper | None = None,
    style: SceneStyle | None = None,
) -> Path:
    """Render the first ``scenes`` scenes of the dataset these arguments define and save the grid
    as a PNG at ``path``; return the path."""
    camera = format_camera(fmt, size)
    with TabletopWorld() as world:
        samples = [
            make_scene(
                world,
                camera,
                seed,
                i,
                objects,
                background,
                object_set,
                gripper,
                views,
                sampling,
                style,
            )
            for i in range(scenes)
        ]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(
        str(path), preview_grid(samples)[..., ::-1], [cv2.IMWRITE_PNG_COMPRESSION, 9]
    ):
        raise OSError(f"could not write {path}")
    return path
