"""The simulated oracle: the antipodal labeller playing a perfect grasp network.

A :data:`pegg.control.grasper.Predictor` for :class:`pegg.control.ClosedLoopGrasper`, so the
closed loop runs in simulation without a trained network; it needs the simulator's segmentation.
On the metric pipeline (:meth:`OraclePredictor.metric`) it is the network inside
:func:`pegg.inference.metric.grasps.predict_metric`: each tile's maps are the labels of that tile
of the resampled scene, and the rest (merging, the candidate checks) is the networks' path.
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
from pegg.inference.metric.grasps import predict_metric
from pegg.inference.metric.jaws import JawCheck
from pegg.inference.metric.plane import Plane
from pegg.inference.metric.tiling import Tiling
from pegg.inference.result import Prediction
from pegg.labeller import Sampling, sample_grasps
from pegg.models import GraspMaps
from pegg.scale import TrainingScale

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
        m_per_px: the metric pipeline's scale (metres per tile pixel; default: the camera's on
            a table 0.5 m away, the simulator's start height).
        input_size: the metric pipeline's tile side (pixels).
    """

    modality = "d"

    def __init__(
        self,
        intrinsics: PinholeCamera,
        rng: np.random.Generator,
        gripper: Gripper | None = None,
        sampling: Sampling | None = None,
        table_z: float = 0.0,
        m_per_px: float | None = None,
        input_size: int = 128,
    ) -> None:
        self.intrinsics = intrinsics
        self.rng = rng
        self.gripper = gripper or Gripper()
        self.sampling = sampling or Sampling(candidates=128)
        self.table_z = float(table_z)
        self.input_size = int(input_size)
        start = 0.5 / intrinsics.fx if m_per_px is None else float(m_per_px)
        self.scale = TrainingScale.given(start, "the simulated oracle")

    def table_depth(self, T_world_camera: np.ndarray) -> float:
        """z-depth (metres) of the table plane along the optical axis."""
        height = T_world_camera[2, 3] - self.table_z
        down = -T_world_camera[2, 2]  # cosine between the optical axis and world -z
        if down <= 1e-3:
            raise ValueError("OraclePredictor: the camera does not look down at the table")
        return float(height / down)

    def _scene(self, observation: Observation) -> tuple[np.ndarray, np.ndarray]:
        """The frame's noise-free depth (holes at infinity) and segmentation."""
        if observation.segmentation is None:
            raise ValueError("OraclePredictor needs observation.segmentation (simulation only)")
        depth = observation.depth if observation.true_depth is None else observation.true_depth
        return np.where(depth > 0, depth, np.inf).astype(np.float32), observation.segmentation

    def _label(self, depth: np.ndarray, segmentation: np.ndarray, table_depth: float, fx: float):
        return sample_grasps(
            depth, segmentation, table_depth, fx, self.rng, self.gripper, self.sampling
        ).positives

    def labels(self, observation: Observation) -> Grasps:
        """Positive grasps of the frame (camera pixels)."""
        depth, segmentation = self._scene(observation)
        table = self.table_depth(observation.T_world_camera)
        return self._label(depth, segmentation, table, self.intrinsics.fx)

    def __call__(
        self, x: torch.Tensor, observation: Observation, crop: InputCrop
    ) -> Sequence[torch.Tensor]:
        rects = crop.rects_to_input(self.labels(observation).rectangles())
        maps = _target_maps(rects, (crop.size, crop.size))
        return tuple(torch.from_numpy(m)[None, None] for m in maps)

    def tile_maps(self, observation: Observation, tiling: Tiling) -> tuple[np.ndarray, ...]:
        """The maps ``(T, 1, S, S)`` of the tiles of ``tiling``: the scene's noise-free depth
        and segmentation resampled onto the tiling's canvas by the nearest pixel (a smoothed
        depth blurs the edges the labeller's contacts are found on), labelled there at the
        canvas's focal length and drawn as on one image, then cut into the tiles (so quality
        compares across tiles)."""
        depth, segmentation = self._scene(observation)
        rows, cols = (np.arange(n) for n in tiling.canvas)
        frame_r, frame_c = tiling.to_frame(rows, cols)
        r = np.clip(np.rint(frame_r).astype(np.int64), 0, segmentation.shape[0] - 1)
        c = np.clip(np.rint(frame_c).astype(np.int64), 0, segmentation.shape[1] - 1)
        canvas_depth = depth[r[:, None], c[None, :]]  # the nearest pixel: edges stay sharp
        canvas_labels = segmentation[r[:, None], c[None, :]]
        fx = tiling.camera(self.intrinsics).fx
        table = self.table_depth(observation.T_world_camera)
        rects = self._label(canvas_depth, canvas_labels, table, fx).rectangles()
        canvas = _target_maps(np.asarray(rects).reshape(-1, 4, 2), tiling.canvas)
        return tuple(tiling.tiles(m)[:, None] for m in canvas)

    def metric(
        self,
        observation: Observation,
        intrinsics: PinholeCamera,
        plane: Plane | None,
        k: int,
        roi: tuple[int, int, int, int] | None = None,
    ) -> Prediction:
        """The best ``k`` grasps of the frame (centred in ``roi`` ``(x, y, w, h)``, default the
        whole frame) on the metric path
        (:func:`pegg.inference.metric.grasps.predict_metric` at :attr:`scale` in tiles of
        :attr:`input_size`, the default jaw check, on the sensor's depth), the tiles' maps
        being :meth:`tile_maps`."""
        planned: list[Tiling] = []

        def maps(x: np.ndarray) -> GraspMaps:
            tiles = self.tile_maps(observation, planned[-1])
            return GraspMaps(*(torch.from_numpy(m) for m in tiles))

        return predict_metric(
            maps,
            self.modality,
            self.input_size,
            self.scale,
            None,
            observation.depth,
            intrinsics,
            roi,
            k=k,
            jaws=JawCheck(),
            plane=plane,
            on_tiling=planned.append,
            separation_m=None,  # min_distance input pixels apart, as the table was measured
        )


def _target_maps(rects: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The mean training target ``(4, H, W)`` float32 of rectangles ``(N, 4, 2)`` (class
    docstring): quality normalised to 1 where most are, then the mean ``cos 2 theta``,
    ``sin 2 theta`` and opening / 150 of those covering each pixel (background: 1, 0, 0)."""
    count = np.zeros(shape, np.float32)
    sums = np.zeros((3, *shape), np.float32)  # cos(2 theta), sin(2 theta), opening / 150
    for rect in rects:
        covered, angle, opening_px = draw_grasp_maps(rect[None], shape)
        count += covered
        sums += covered * np.stack(
            [np.cos(2 * angle), np.sin(2 * angle), opening_px / OPENING_SCALE]
        )
    seen = count > 0
    mean = np.where(seen, sums / np.maximum(count, 1), [[[1.0]], [[0.0]], [[0.0]]])
    maps = np.concatenate([(count / max(count.max(), 1))[None], mean]).astype(np.float32)
    maps[3] = np.clip(maps[3], 0.0, 1.0)
    return maps
