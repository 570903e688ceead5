"""Pictures: grasps and rectangles drawn on images, figures of the maps, PNG files."""

import cv2
import numpy as np
import pytest
import torch

from pegg.geometry import Grasps
from pegg.viz import draw_grasps, draw_rectangles, grasp_figure, save_png, to_rgb

RED, YELLOW, GREEN = (255, 40, 40), (255, 230, 0), (0, 200, 0)


def grasp() -> Grasps:
    """Axis-aligned grasp: corners (24, 17), (24, 47), (40, 47), (40, 17); jaws at columns 47
    (corner 1 -> 2) and 17 (corner 3 -> 0)."""
    return Grasps(np.array([[32.0, 32.0]]), np.array([0.0]), np.array([30.0]), np.array([16.0]))


def test_jaws_are_drawn_in_the_jaw_colour_and_the_rest_in_the_grasp_colour():
    img = draw_grasps(np.zeros((64, 64, 3), np.uint8), grasp(), color=RED, jaw_color=YELLOW)
    assert img[32, 47].tolist() == list(YELLOW)
    assert img[32, 17].tolist() == list(YELLOW)
    assert img[32, 32].tolist() == list(RED)  # centre dot
    assert img[24, 32, 0] > 200 and img[24, 32, 1] < 60  # grasp-axis side edge: red
    assert img[5, 5].tolist() == [0, 0, 0]


def test_grasps_as_torch_tensors_are_drawn_too():
    g = grasp()
    tg = Grasps(*(torch.from_numpy(x) for x in (g.centres, g.angles, g.openings, g.jaws)))
    img = np.zeros((64, 64, 3), np.uint8)
    assert np.array_equal(draw_grasps(img, tg), draw_grasps(img, g))


def test_draw_rectangles_outlines_ground_truth_on_depth():
    depth = np.linspace(0.5, 0.7, 64 * 64, dtype=np.float32).reshape(64, 64)
    img = draw_rectangles(depth, grasp().rectangles(), color=GREEN, thickness=2)
    assert img.shape == (64, 64, 3) and img.dtype == np.uint8
    assert img[32, 47].tolist() == list(GREEN)
    assert img[32, 32].tolist() == to_rgb(depth)[32, 32].tolist()  # inside: untouched


def test_depth_is_colour_mapped_and_float_rgb_scaled():
    depth = np.linspace(0.0, 1.0, 16, dtype=np.float32).reshape(4, 4)
    rgb = to_rgb(depth)
    assert rgb.shape == (4, 4, 3) and rgb[0, 0].tolist() != rgb[3, 3].tolist()
    assert to_rgb(np.full((2, 2, 3), 0.5))[0, 0].tolist() == [128, 128, 128]
    with pytest.raises(ValueError, match="image"):
        to_rgb(np.zeros((4, 4, 2)))


def test_grasp_figure_is_written_as_a_png_of_fixed_size(tmp_path):
    rng = np.random.default_rng(0)
    maps = [torch.from_numpy(rng.uniform(0, 1, (64, 64)).astype(np.float32)) for _ in range(3)]
    fig = grasp_figure(
        rng.uniform(0, 1, (64, 64)),
        *maps,
        grasps=grasp(),
        gt_rects=grasp().rectangles(),
        title="epoch 0",
    )
    small = grasp_figure(np.zeros((32, 32, 3), np.uint8), *(m[:32, :32] for m in maps))
    assert fig.dtype == np.uint8 and fig.shape == small.shape == (336, 1280, 3)
    path = save_png(fig, tmp_path / "figs" / "val.png")
    back = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
    assert back.shape == fig.shape and np.array_equal(back, fig)
    assert back.std() > 10  # not a blank picture


def test_drawn_grasps_survive_the_png_round_trip(tmp_path):
    img = draw_grasps(np.zeros((64, 64, 3), np.uint8), grasp())
    back = cv2.imread(str(save_png(img, tmp_path / "g.png")))[..., ::-1]
    assert back.shape == (64, 64, 3) and back[32, 47].tolist() == list(YELLOW)


def test_save_png_rejects_float_arrays(tmp_path):
    with pytest.raises(ValueError, match="uint8"):
        save_png(np.zeros((4, 4, 3)), tmp_path / "x.png")
