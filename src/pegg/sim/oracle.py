"""The simulated oracle: the antipodal labeller playing a perfect grasp network.

A :data:`pegg.control.grasper.Predictor` for :class:`pegg.control.ClosedLoopGrasper`, so the
closed loop runs in simulation without a trained network; it needs the simulator's segmentation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from pegg.camera import PinholeCamera
from pegg.control.grasper import InputCrop, Observation
from pegg.encoding import OPENING_SCALE, draw_grasp_maps
from pegg.geometry import Grasps
from pegg.gripper import Gripper
from pegg.labeller import Sampling, sample_grasps

__all__ = ["OraclePredictor"]


class OraclePredictor:
    """The simulated perfect network: the expected training target of the current frame.

    The frame's (noise-free) depth and segmentation are labelled with the antipodal labeller
    (:func:`pegg.labeller.sample_grasps`, as the synthetic data); the maps are what a network
    trained with a squared loss on such labels would predict, the mean of the targets of the
    positive grasps (``pegg.encoding.draw_grasp_maps`` of each): quality = how many grasps cover
    a pixel (normalised to 1 at the most covered), ``cos(2 theta)``, ``sin(2 theta)`` and
    opening = the means over the covering grasps (so the angle is their circular mean),
    background as in the targets (cos 1, sin 0, opening 0).

    Needs ``observation.segmentation`` and a camera looking down on a table plane at world height
    ``table_z`` (its z-depth is taken along the optical axis from the camera pose).

    Args:
        intrinsics: the camera's intrinsics (the labeller converts gripper metres with ``fx``).
        rng: random generator of the labeller's candidates (one draw per frame).
        gripper: the gripper the labels are made for (default: ``Gripper()``, the synthetic
            data's).
        sampling: the labeller's effort (default: 128 candidates per object).
        table_z: world height of the table plane (metres).
    """

    def __init__(
        self,
        intrinsics: PinholeCamera,
        rng: np.random.Generator,
        gripper: Gripper | None = None,
        sampling: Sampling | None = None,
        table_z: float = 0.0,
    ) -> None:
        self.intrinsics = intrinsics
        self.rng = rng
        self.gripper = gripper or Gripper()
        self.sampling = sampling or Sampling(candidates=128)
        self.table_z = float(table_z)

    def table_depth(self, T_world_camera: np.ndarray) -> float:
        """z-depth (metres) of the table plane along the optical axis."""
        height = T_world_camera[2, 3] - self.table_z
        down = -T_world_camera[2, 2]  # cosine between the optical axis and world -z
        if down <= 1e-3:
            raise ValueError("OraclePredictor: the camera does not look down at the table")
        return float(height / down)

    def labels(self, observation: Observation) -> Grasps:
        """Positive grasps of the frame (camera pixels)."""
        if observation.segmentation is None:
            raise ValueError("OraclePredictor needs observation.segmentation (simulation only)")
        depth = observation.depth if observation.true_depth is None else observation.true_depth
        depth = np.where(depth > 0, depth, np.inf).astype(np.float32)
        return sample_grasps(
            depth,
            observation.segmentation,
            self.table_depth(observation.T_world_camera),
            self.intrinsics.fx,
            self.rng,
            self.gripper,
            self.sampling,
        ).positives

    def __call__(
        self, x: torch.Tensor, observation: Observation, crop: InputCrop
    ) -> Sequence[torch.Tensor]:
        shape = (crop.size, crop.size)
        count = np.zeros(shape, np.float32)
        sums = np.zeros((3, *shape), np.float32)  # cos(2 theta), sin(2 theta), opening / 150
        for rect in crop.rects_to_input(self.labels(observation).rectangles()):
            covered, angle, opening_px = draw_grasp_maps(rect[None], shape)
            count += covered
            sums += covered * np.stack(
                [np.cos(2 * angle), np.sin(2 * angle), opening_px / OPENING_SCALE]
            )
        seen = count > 0
        mean = np.where(seen, sums / np.maximum(count, 1), [[[1.0]], [[0.0]], [[0.0]]])
        maps = np.concatenate([(count / max(count.max(), 1))[None], mean]).astype(np.float32)
        maps[3] = np.clip(maps[3], 0.0, 1.0)
        return tuple(torch.from_numpy(m)[None, None] for m in maps)
