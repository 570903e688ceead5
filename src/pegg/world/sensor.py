"""Depth sensor models applied to the renderer's perfect depth (numpy, OpenCV), one registry name
each (:data:`SENSORS`, :func:`sense`).

Every model takes the perfect z-depth (H, W) in metres, the image's focal length ``fx`` (pixels)
and the scene's generator, and returns float32 metres with holes ``0.0``; it draws only from
that generator, so a scene's sensor depth is fixed by the scene's seed.

- ``perfect``: the rendered depth itself.
- ``stereo`` (:func:`stereo_depth`): a horizontal stereo pair (5 cm baseline), disparity noise and
  1/8 px quantisation, occlusion holes, edge dropouts, speckles.
- ``structured_light`` (:func:`structured_light_depth`): a Kinect v1-like projector-camera pair.
- ``active_stereo`` (:func:`active_stereo_depth`): a RealSense D4xx-like IR stereo pair.
- ``industrial`` (:func:`industrial_depth`): an industrial structured-light camera (Zivid,
  Photoneo-like): accurate, but blind on dark and shiny surfaces.

A baseline ``b`` (metres) gives disparity ``d = fx * b / z`` (pixels). Quantising ``d`` in steps
of ``q`` pixels quantises depth in steps of about ``z^2 q / (fx b)``: the step grows with the
square of the distance. Models of real sensors quantise at their native focal length
(``native_fx_px``), so the depth step does not depend on the rendered image's size.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

from pegg.world.options import SENSOR_NAMES

__all__ = [
    "SENSORS",
    "active_stereo_depth",
    "industrial_depth",
    "perfect_depth",
    "sense",
    "stereo_depth",
    "structured_light_depth",
]

_EDGE_GRADIENT_M = 0.004  # depth change per pixel (metres) that marks a depth edge


def _occluded(disparity: np.ndarray, side: str = "right") -> np.ndarray:
    """Pixels (H, W) bool hidden from a second viewpoint (camera or projector) on ``side`` of the
    reference camera: a pixel is hidden when a pixel ``k`` columns towards that side is at least
    ``k`` pixels of disparity closer (it maps onto the same spot seen from there). The holes lie
    beside foreground edges, on the side away from the second viewpoint."""
    flip = side == "left"
    d = disparity[:, ::-1] if flip else disparity
    holes = np.zeros(d.shape, bool)
    reach = int(min(np.ceil(d.max() - d.min()), 96))
    for k in range(1, reach + 1):
        holes[:, :-k] |= d[:, k:] - d[:, :-k] >= k
    return holes[:, ::-1] if flip else holes


def _depth_edges(depth: np.ndarray, dilate_px: int = 1) -> np.ndarray:
    """Pixels (H, W) bool within ``dilate_px`` of a depth edge (gradient over 4 mm per pixel)."""
    grad_r, grad_c = np.gradient(depth.astype(np.float32))
    edges = np.hypot(grad_r, grad_c) > _EDGE_GRADIENT_M
    kernel = np.ones((2 * dilate_px + 1, 2 * dilate_px + 1), np.uint8)
    return cv2.dilate(edges.astype(np.uint8), kernel).astype(bool)


def _quantised_depth(
    depth: np.ndarray,
    rng: np.random.Generator,
    fx: float,
    baseline_m: float,
    noise_px: float,
    subpixel: float,
) -> np.ndarray:
    """Depth (float32) through a disparity ``fx * b / z`` with Gaussian noise ``noise_px`` and
    quantisation in steps of ``subpixel`` pixels."""
    disparity = fx * baseline_m / depth.astype(np.float64)
    noisy = disparity + rng.normal(0.0, noise_px, depth.shape)
    noisy = np.round(noisy / subpixel) * subpixel
    return (fx * baseline_m / np.maximum(noisy, subpixel)).astype(np.float32)


def _speckles(
    rng: np.random.Generator, shape: tuple[int, ...], rate: float, size_px: int
) -> np.ndarray:
    """Small dropout blobs (H, W) bool: seeds with probability ``rate`` grown to ``size_px``."""
    seeds = (rng.random(shape) < rate).astype(np.uint8)
    if size_px <= 1:
        return seeds.astype(bool)
    return cv2.dilate(seeds, np.ones((size_px, size_px), np.uint8)).astype(bool)


def perfect_depth(depth: np.ndarray) -> np.ndarray:
    """The rendered z-depth itself (a float32 copy)."""
    return depth.astype(np.float32, copy=True)


def stereo_depth(
    depth: np.ndarray,
    fx: float,
    rng: np.random.Generator,
    baseline_m: float = 0.05,
    disparity_noise_px: float = 0.15,
    subpixel: float = 1 / 8,
    edge_dropout: float = 0.5,
    speckle_rate: float = 0.002,
) -> np.ndarray:
    """Noisy z-depth (H, W) float32 metres with holes (``0.0``) from perfect z-depth ``depth``
    (metres) and the focal length ``fx`` (pixels): disparity noise ``disparity_noise_px`` and
    quantisation ``subpixel`` (pixels of the image), occlusion holes left of foreground edges,
    a fraction ``edge_dropout`` of the depth-edge pixels and ``speckle_rate`` of all dropped."""
    disparity = fx * baseline_m / depth.astype(np.float64)
    out = _quantised_depth(depth, rng, fx, baseline_m, disparity_noise_px, subpixel)
    holes = _occluded(disparity)
    holes |= _depth_edges(depth) & (rng.random(depth.shape) < edge_dropout)
    holes |= rng.random(depth.shape) < speckle_rate
    out[holes] = 0.0
    return out


def structured_light_depth(
    depth: np.ndarray,
    fx: float,
    rng: np.random.Generator,
    baseline_m: float = 0.075,
    native_fx_px: float = 580.0,
    disparity_noise_px: float = 0.06,
    subpixel: float = 1 / 8,
    projector_side: str = "right",
    edge_dropout: float = 0.3,
    speckle_rate: float = 0.0015,
    speckle_size_px: int = 2,
) -> np.ndarray:
    """A Kinect v1-like structured-light depth (H, W) float32 metres, holes ``0.0``.

    Disparity at the sensor's native focal length ``native_fx_px`` (580 px for 640 px images)
    with noise ``disparity_noise_px`` (0.03-0.1 px) and quantisation ``subpixel`` (1/8 px): the
    depth step is ``z^2 subpixel / (native_fx_px * baseline_m)``, about 0.5 mm at 0.4 m and
    2.3 mm at 0.9 m. The projector sits ``baseline_m`` (5-10 cm) to the ``projector_side`` of the
    camera, so surfaces it cannot light (shadow holes) lie beside foreground edges on the other
    side; ``edge_dropout`` (0-1) of the depth-edge pixels and speckle blobs of
    ``speckle_size_px`` pixels seeded at ``speckle_rate`` (0-0.01) are lost too."""
    disparity = fx * baseline_m / depth.astype(np.float64)
    out = _quantised_depth(depth, rng, native_fx_px, baseline_m, disparity_noise_px, subpixel)
    holes = _occluded(disparity, projector_side)
    holes |= _depth_edges(depth) & (rng.random(depth.shape) < edge_dropout)
    holes |= _speckles(rng, depth.shape, speckle_rate, speckle_size_px)
    out[holes] = 0.0
    return out


def active_stereo_depth(
    depth: np.ndarray,
    fx: float,
    rng: np.random.Generator,
    baseline_m: float = 0.055,
    native_fx_px: float = 640.0,
    disparity_noise_px: float = 0.08,
    subpixel: float = 1 / 16,
    fatten_px: int = 2,
    flying_rate: float = 0.6,
    hole_fraction: float = 0.01,
    jump_m: float = 0.01,
) -> np.ndarray:
    """A RealSense D4xx-like active-stereo depth (H, W) float32 metres, holes ``0.0``.

    Disparity at ``native_fx_px`` with noise ``disparity_noise_px`` (0.05-0.15 px), quantised
    in ``subpixel`` steps; the matching window fattens foreground edges by ``fatten_px`` pixels
    (0-4) into the background; pixels on the remaining depth jumps (over ``jump_m`` metres) become
    flying pixels, with probability ``flying_rate`` (0-1), at a depth uniformly between the
    foreground and background around them; occlusion holes lie left of foreground edges (second
    imager ``baseline_m`` to the right) and blobs covering about ``hole_fraction`` (0-0.05) of
    the image are lost where matching fails."""
    disparity = fx * baseline_m / depth.astype(np.float64)
    true = depth.astype(np.float32)
    if fatten_px > 0:
        kernel = np.ones((2 * fatten_px + 1, 2 * fatten_px + 1), np.uint8)
        nearer = cv2.erode(true, kernel)
        true = np.where(nearer < true - jump_m, nearer, true)
    out = _quantised_depth(true, rng, native_fx_px, baseline_m, disparity_noise_px, subpixel)
    near, far = cv2.erode(true, np.ones((3, 3), np.uint8)), cv2.dilate(true, np.ones((3, 3)))
    jumps = (far - near > jump_m) & (rng.random(depth.shape) < flying_rate)
    mix = rng.random(depth.shape).astype(np.float32)
    out[jumps] = (near + mix * (far - near))[jumps]
    holes = _occluded(disparity)
    if hole_fraction > 0:
        h, w = depth.shape
        field = cv2.resize(rng.random((max(h // 16, 2), max(w // 16, 2))), (w, h))
        holes |= field < np.quantile(field, hole_fraction)
    out[holes] = 0.0
    return out


def industrial_depth(
    depth: np.ndarray,
    fx: float,
    rng: np.random.Generator,
    rgb: np.ndarray | None = None,
    shiny: np.ndarray | None = None,
    noise_m: float = 0.0002,
    baseline_m: float = 0.1,
    dark_level: float = 0.12,
    dark_dropout: float = 0.7,
    highlight_level: float = 0.75,
    shiny_dropout: float = 0.25,
) -> np.ndarray:
    """An industrial structured-light depth (H, W) float32 metres, holes ``0.0``.

    Gaussian noise ``noise_m`` (0.05-0.5 mm), no visible quantisation, projector shadows of a
    ``baseline_m`` (5-20 cm) projector on the right; dropouts where the projected pattern is not
    seen: on dark pixels (luminance of ``rgb``, 0-1, below ``dark_level``) with a probability
    rising to ``dark_dropout`` at black, and on ``shiny`` pixels (H, W) bool, always on their
    specular highlights (luminance over ``highlight_level``) and with ``shiny_dropout`` (0-1)
    elsewhere. Without ``rgb`` or ``shiny`` that cue is skipped."""
    out = (depth.astype(np.float64) + rng.normal(0.0, noise_m, depth.shape)).astype(np.float32)
    holes = _occluded(fx * baseline_m / depth.astype(np.float64))
    draw = rng.random(depth.shape)
    if rgb is not None:
        luminance = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
        darkness = np.clip((dark_level - luminance) / dark_level, 0.0, 1.0)
        holes |= draw < dark_dropout * darkness
        if shiny is not None:
            highlight = shiny & (luminance > highlight_level)
            holes |= highlight | (shiny & (rng.random(depth.shape) < shiny_dropout))
    out[holes] = 0.0
    return out


SensorModel = Callable[..., np.ndarray]

SENSORS: dict[str, SensorModel] = dict(
    zip(
        SENSOR_NAMES,
        (
            lambda depth, fx, rng, rgb, shiny: perfect_depth(depth),
            lambda depth, fx, rng, rgb, shiny: stereo_depth(depth, fx, rng),
            lambda depth, fx, rng, rgb, shiny: structured_light_depth(depth, fx, rng),
            lambda depth, fx, rng, rgb, shiny: active_stereo_depth(depth, fx, rng),
            lambda depth, fx, rng, rgb, shiny: industrial_depth(depth, fx, rng, rgb, shiny),
        ),
        strict=True,
    )
)
"""The sensor models by name (:data:`pegg.world.options.SENSOR_NAMES`, in order), each called
as ``model(depth, fx, rng, rgb, shiny)`` with its default parameters (:func:`sense`)."""


def sense(
    name: str,
    depth: np.ndarray,
    fx: float,
    rng: np.random.Generator,
    rgb: np.ndarray | None = None,
    shiny: np.ndarray | None = None,
) -> np.ndarray:
    """The depth (H, W) float32 metres, holes ``0.0``, that sensor model ``name`` of
    :data:`SENSORS` makes of perfect z-depth ``depth`` (metres) seen with focal length ``fx``
    (pixels), the rendered ``rgb`` (H, W, 3) uint8 and the ``shiny`` object pixels (H, W) bool."""
    if name not in SENSORS:
        raise ValueError(f"sensor must be one of {', '.join(SENSORS)}; got {name!r}")
    return SENSORS[name](depth, fx, rng, rgb, shiny)
