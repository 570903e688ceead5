"""The picture ``pegg-predict`` writes per frame: the grasps drawn with their rank numbers, the
network's tiles and the searched region outlined, and a legend (rank, quality, opening in mm).

Drawn with :func:`pegg.viz.draw_grasps` on the colour image (or the colour-mapped depth);
the legend is a panel to the right of the image. Pixels are ``(row, col)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np

from pegg.inference.files.records import rows_grasps
from pegg.viz import draw_grasps, to_rgb

__all__ = ["prediction_picture"]

TILE_COLOUR = (80, 170, 255)
REGION_COLOUR = (0, 230, 120)
TEXT_COLOUR = (255, 255, 255)
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _text(image: np.ndarray, text: str, xy: tuple[int, int], scale: float, colour) -> None:
    """``text`` at ``xy`` (x, y) with a dark outline so it reads on any background."""
    thick = max(1, round(scale * 2))
    cv2.putText(image, text, xy, _FONT, scale, (0, 0, 0), thick + 3, cv2.LINE_AA)
    cv2.putText(image, text, xy, _FONT, scale, colour, thick, cv2.LINE_AA)


def _legend(
    rows: list[dict[str, Any]], height: int, scale: float, notes: Sequence[str]
) -> np.ndarray:
    """A dark panel ``height`` pixels high listing the grasps and ``notes``, as wide as its text."""
    metric = bool(rows) and "opening_m" in rows[0]
    lines = ["rank  quality  opening " + ("(mm)" if metric else "(px)")] + [
        f"{r['rank']:>3}    {r['quality']:.2f}     "
        + (f"{1000 * r['opening_m']:.0f}" if metric else f"{r['opening_px']:.0f}")
        for r in rows
    ]
    if not rows:
        lines.append("no grasp")
    lines += ["", *notes]
    size = scale * 0.8
    (_, text_h), _ = cv2.getTextSize("Ag", _FONT, size, 1)
    width = max(cv2.getTextSize(t, _FONT, size, 2)[0][0] for t in lines) + 20
    panel = np.full((height, width, 3), 30, dtype=np.uint8)
    for i, text in enumerate(lines):
        y = 8 + (i + 1) * int(text_h * 1.8)
        if y > height - 4:
            break
        cv2.putText(panel, text, (10, y), _FONT, size, TEXT_COLOUR, 1, cv2.LINE_AA)
    return panel


def prediction_picture(
    background: np.ndarray,
    rows: list[dict[str, Any]],
    tiles: np.ndarray | None = None,
    roi: tuple[int, int, int, int] | None = None,
    workspace_mask: np.ndarray | None = None,
    notes: Sequence[str] = (),
) -> np.ndarray:
    """RGB uint8 picture of one frame's grasp records ``rows`` (best first) on ``background``
    (colour ``(H, W, 3)`` or depth ``(H, W)``): grasps with their rank, the ``tiles``
    ``(N, 4)`` (top, left, bottom, right frame pixels, :meth:`Tiling.frame_boxes`) in blue, the
    ``roi`` ``(x, y, w, h)`` and the ``workspace_mask``'s outline in green, and a legend
    panel (with ``notes``, e.g. the tiling, below it)."""
    image = draw_grasps(to_rgb(background), rows_grasps(rows), thickness=2)
    height, width = image.shape[:2]
    scale = max(0.45, min(width, height) / 900)
    for top, left, bottom, right in [] if tiles is None else np.asarray(tiles):
        cv2.rectangle(
            image,
            (int(round(left)), int(round(top))),
            (int(round(right)) - 1, int(round(bottom)) - 1),
            TILE_COLOUR,
            1,
        )
    if roi is not None:
        x, y, w, h = roi
        cv2.rectangle(image, (x, y), (x + w - 1, y + h - 1), REGION_COLOUR, 2)
    if workspace_mask is not None:
        contours, _ = cv2.findContours(
            np.asarray(workspace_mask, dtype=np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
        )
        cv2.drawContours(image, contours, -1, REGION_COLOUR, 2)
    for r in rows:
        offset = int(8 * scale) + 3
        xy = (int(round(r["col"])) + offset, int(round(r["row"])) - offset)
        _text(image, str(r["rank"]), xy, scale * 1.1, TEXT_COLOUR)
    return np.concatenate([image, _legend(rows, height, scale, notes)], axis=1)
