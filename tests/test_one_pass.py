"""Specification of the metric path's one pass over the resampled frame and of its tiles: the
same maps away from the tiles' borders, the same grasps, also at a tile seam."""

import numpy as np
import pytest
import torch
from torch import nn

from pegg.camera import PinholeCamera
from pegg.data.normalise import make_input
from pegg.inference.metric.grasps import predict_metric
from pegg.inference.metric.tiling import MAX_PASS_PIXELS, Tiling, run_passes
from pegg.models import GraspMaps
from pegg.scale import TrainingScale

SIZE, MIN_DISTANCE = 32, 4
CAMERA = PinholeCamera(width=80, height=64, fx=100.0, fy=100.0, cx=39.5, cy=31.5)
RADIUS = 2  # the stand-in network's receptive field: two 3x3 convolutions


class SmallConvNet(nn.Module):
    """A stand-in network with a receptive field of ``RADIUS`` pixels: quality high where the
    normalised depth is below its surroundings (two 3x3 convolutions, zero padded as the
    grasp networks are), angle 0, an opening of 15 input pixels."""

    def __init__(self) -> None:
        super().__init__()
        self.blur = nn.Conv2d(1, 1, 3, padding=1, bias=False)
        self.lift = nn.Conv2d(1, 1, 3, padding=1, bias=False)
        nn.init.constant_(self.blur.weight, 1 / 9)
        nn.init.constant_(self.lift.weight, 0.0)
        with torch.no_grad():
            self.lift.weight[0, 0, 1, 1] = -20.0
            self.lift.weight[0, 0, 0, 1] = -1.0

    def forward(self, x: torch.Tensor) -> GraspMaps:
        q = self.lift(self.blur(x)).clamp(0, 1)
        return GraspMaps(q, torch.ones_like(q), torch.zeros_like(q), torch.full_like(q, 0.1))


NET = SmallConvNet().eval()


def maps(x):
    with torch.no_grad():
        return NET(torch.as_tensor(x))


def bumps_frame(centres, plane_m=0.5, radius_px=7):
    """A flat table ``plane_m`` away with paraboloid bumps closest at ``centres`` (row, col),
    4 cm high, each next one 1 cm lower."""
    rows, cols = np.indices((CAMERA.height, CAMERA.width))
    depth = np.full(rows.shape, plane_m)
    for i, (row, col) in enumerate(centres):
        d2 = ((rows - row) ** 2 + (cols - col) ** 2) / radius_px**2
        depth = np.minimum(depth, plane_m - (0.04 - 0.01 * i) * np.clip(1 - d2, 0, None))
    return depth.astype(np.float32)


def test_the_canvas_runs_in_one_pass_padded_to_the_stride_up_to_the_pixel_limit():
    one = Tiling.plan((0, 0, 64, 80), 1.25, SIZE, 24, multiple=8)
    assert one.one_pass and one.starts == ((0, 0),)
    assert one.canvas == (80, 104) and one.shape == one.canvas  # 100 columns -> 104
    tiled = Tiling.plan((0, 0, 64, 80), 1.25, SIZE, 24, multiple=8, max_pixels=80 * 104 - 1)
    assert not tiled.one_pass and tiled.shape == (SIZE, SIZE) and len(tiled.starts) > 1
    assert tiled.canvas == one.canvas  # the same canvas, only cut
    assert MAX_PASS_PIXELS >= 1280 * 720  # a whole frame at its own scale is still one pass


def test_tiles_compute_the_one_pass_maps_away_from_their_borders():
    one = Tiling.plan((0, 0, 64, 80), 1.25, SIZE, 24, multiple=8)
    tiled = Tiling.plan((0, 0, 64, 80), 1.25, SIZE, 24, multiple=8, max_pixels=0)
    rng = np.random.default_rng(0)
    canvas = rng.uniform(0.4, 0.6, one.canvas).astype(np.float32)
    x = make_input(canvas, None, "d")  # normalised once, for both
    whole = maps(one.inputs(x)).quality[0, 0].numpy()
    tiles = run_passes(maps, tiled.inputs(x), max_pixels=2 * SIZE * SIZE).quality[:, 0].numpy()
    assert len(tiles) == len(tiled.starts) > 2  # run in batches of two tiles
    inner = slice(RADIUS, SIZE - RADIUS)
    for (r, c), tile in zip(tiled.starts, tiles, strict=True):
        want = whole[r : r + SIZE, c : c + SIZE]
        np.testing.assert_allclose(tile[inner, inner], want[inner, inner], atol=1e-6)
    # at their borders inside the canvas the tiles see their own zero padding instead
    edges = [
        np.abs(tile[:, 0] - whole[r : r + SIZE, c]).max()
        for (r, c), tile in zip(tiled.starts, tiles, strict=True)
        if c > 0
    ]
    assert max(edges) > 0.1


@pytest.mark.parametrize(
    "centres",
    [
        [(32, 22), (30, 58)],  # one bump on the seam of the first two tile columns
        [(20, 20), (44, 60)],
    ],
)
def test_one_pass_and_tiles_find_the_same_grasps(centres):
    depth = bumps_frame(centres)
    scale = TrainingScale.given(0.004)  # the frame is 5 mm/px: factor 1.25
    runs = [
        predict_metric(
            maps,
            "d",
            SIZE,
            scale,
            None,
            depth,
            CAMERA,
            k=5,
            min_distance=MIN_DISTANCE,
            multiple=8,
            pass_pixels=pixels,
        )
        for pixels in (MAX_PASS_PIXELS, 0)
    ]
    one, tiled = runs
    assert one.tiling.one_pass and len(tiled.tiling.starts) > 4
    assert len(one.grasps) == len(tiled.grasps) == len(centres)
    # the same grasps in the same order; the qualities differ slightly where the smoothing of
    # the quality map reaches a tile's border
    np.testing.assert_allclose(tiled.grasps.centres, one.grasps.centres, atol=1e-3)
    np.testing.assert_allclose(tiled.grasps.quality, one.grasps.quality, atol=0.02)
    np.testing.assert_allclose(one.grasps.centres, centres, atol=0.6)  # at the bumps' tops
