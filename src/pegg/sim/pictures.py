"""Pictures of recorded attempts: camera frames with the tracked grasp, then a side view."""

from __future__ import annotations

import cv2
import numpy as np

from pegg.sim.attempt import AttemptResult
from pegg.viz import draw_grasps

__all__ = ["episode_strip"]


def episode_strip(attempt: AttemptResult, frames: int = 5, height: int = 200) -> np.ndarray:
    """A picture of one recorded attempt: ``frames`` camera images spread over the closed loop
    with the tracked grasp (``pegg.viz.draw_grasps``) and the time, then the side view after
    the lift, side by side (RGB uint8)."""
    if not attempt.snapshots:
        raise ValueError("episode_strip: the attempt was not recorded (run_attempt(record=True))")
    picks = np.unique(np.linspace(0, len(attempt.snapshots) - 1, frames).round().astype(int))
    panels = []
    for i in picks:
        shot = attempt.snapshots[i]
        image = shot.rgb if shot.grasp is None else draw_grasps(shot.rgb, shot.grasp)
        image = cv2.resize(image, (height, height), interpolation=cv2.INTER_NEAREST)
        label = f"t={shot.time_s:.2f}s" + (" lost" if shot.grasp is None else "")
        panels.append(_label(image, label))
    if attempt.side_view is not None:
        side = cv2.resize(attempt.side_view, (height, height), interpolation=cv2.INTER_AREA)
        panels.append(_label(side, f"{attempt.outcome} (side view)"))
    gap = np.full((height, 4, 3), 255, np.uint8)
    strip = [panels[0]]
    for panel in panels[1:]:
        strip += [gap, panel]
    return np.concatenate(strip, axis=1)


def _label(image: np.ndarray, text: str) -> np.ndarray:
    out = image.copy()
    cv2.rectangle(out, (0, 0), (out.shape[1], 18), (0, 0, 0), -1)
    cv2.putText(out, text, (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return out
