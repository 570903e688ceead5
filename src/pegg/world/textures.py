"""Procedural table textures and flat distractor patches for the tabletop world's scenes.

Every function draws from the ``numpy.random.Generator`` it is given, so a scene's texture is
fixed by the scene's seed. Images are ``uint8`` RGB ``(S, S, 3)``; texture pixels are tied to the
table through ``px_per_m`` (texture pixels per metre of table).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from pegg.world.options import BACKGROUNDS as BACKGROUNDS  # re-exported for the scene
from pegg.world.options import STYLED_TABLE_NAMES
from pegg.world.options import TABLE_STYLES as TABLE_STYLES  # re-exported for the style

TEXTURE_KINDS = ("noise", "stripes", "checkers", "blobs")


def random_colour(
    rng: np.random.Generator, saturation: tuple[float, float] = (0.2, 1.0)
) -> np.ndarray:
    """A random RGB colour ``(3,)`` in ``[0, 255]`` (float), drawn in HSV space."""
    hsv = np.array(
        [[[rng.uniform(0, 180), rng.uniform(*saturation) * 255, rng.uniform(0.25, 1.0) * 255]]],
        dtype=np.uint8,
    )
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0].astype(np.float64)


def _value_noise(rng: np.random.Generator, size: int, octaves: int = 4) -> np.ndarray:
    """Fractal value noise in ``[0, 1]``, ``(size, size)`` float32."""
    total = np.zeros((size, size), np.float32)
    cells = int(rng.integers(2, 6))
    amplitude, norm = 1.0, 0.0
    for _ in range(octaves):
        grid = rng.random((cells + 1, cells + 1)).astype(np.float32)
        total += amplitude * cv2.resize(grid, (size, size), interpolation=cv2.INTER_CUBIC)
        norm += amplitude
        amplitude *= 0.5
        cells *= 2
    total /= norm
    lo, hi = float(total.min()), float(total.max())
    return (total - lo) / max(hi - lo, 1e-6)


def _blend(weight: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-pixel mix ``a * (1 - w) + b * w`` of two colours with weights ``(S, S)`` in [0, 1]."""
    w = weight[..., None].astype(np.float64)
    return np.clip(a * (1.0 - w) + b * w, 0, 255).astype(np.uint8)


def _rotated_coordinates(rng: np.random.Generator, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates of a ``(size, size)`` grid rotated by a random angle."""
    phi = rng.uniform(0, math.pi)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    return xx * math.cos(phi) + yy * math.sin(phi), -xx * math.sin(phi) + yy * math.cos(phi)


def _noise(rng: np.random.Generator, size: int) -> np.ndarray:
    return _blend(_value_noise(rng, size), random_colour(rng), random_colour(rng))


def _stripes(rng: np.random.Generator, size: int) -> np.ndarray:
    u, _ = _rotated_coordinates(rng, size)
    period = rng.uniform(size / 40, size / 6)
    wave = 0.5 + 0.5 * np.sin(2 * math.pi * u / period)
    sharpness = rng.uniform(1.0, 12.0)  # soft sine to hard bars
    weight = np.clip((wave - 0.5) * sharpness + 0.5, 0, 1)
    return _blend(weight, random_colour(rng), random_colour(rng))


def _checkers(rng: np.random.Generator, size: int) -> np.ndarray:
    u, v = _rotated_coordinates(rng, size)
    period = rng.uniform(size / 30, size / 5)
    weight = ((np.floor(u / period) + np.floor(v / period)) % 2).astype(np.float32)
    return _blend(weight, random_colour(rng), random_colour(rng))


def _blobs(rng: np.random.Generator, size: int) -> np.ndarray:
    image = np.empty((size, size, 3), np.uint8)
    image[:] = random_colour(rng).astype(np.uint8)
    for _ in range(int(rng.integers(20, 60))):
        centre = (int(rng.integers(0, size)), int(rng.integers(0, size)))
        axes = (
            int(rng.integers(size // 60 + 1, size // 8)),
            int(rng.integers(size // 60 + 1, size // 8)),
        )
        colour = tuple(float(c) for c in random_colour(rng))
        cv2.ellipse(image, centre, axes, rng.uniform(0, 180), 0, 360, colour, -1, cv2.LINE_AA)
    sigma = rng.uniform(0.0, 3.0)
    return cv2.GaussianBlur(image, (0, 0), sigma) if sigma > 0.5 else image


_KINDS = {"noise": _noise, "stripes": _stripes, "checkers": _checkers, "blobs": _blobs}


def plain_texture(rng: np.random.Generator, size: int, light: bool = False) -> np.ndarray:
    """A uniform table colour with a faint low-frequency shading, ``(size, size, 3)`` uint8;
    ``light``: a pale one (saturation under 0.15, value 0.8-1), like Cornell's white table."""
    if light:
        hsv = [[[rng.uniform(0, 180), rng.uniform(0.0, 0.15) * 255, rng.uniform(0.8, 1.0) * 255]]]
        base = cv2.cvtColor(np.array(hsv, dtype=np.uint8), cv2.COLOR_HSV2RGB)[0, 0].astype(
            np.float64
        )
    else:
        base = random_colour(rng, saturation=(0.0, 0.5))
    shade = 0.92 + 0.08 * _value_noise(rng, size, octaves=1)
    return np.clip(base * shade[..., None], 0, 255).astype(np.uint8)


def procedural_texture(rng: np.random.Generator, size: int, kind: str | None = None) -> np.ndarray:
    """A random procedural texture ``(size, size, 3)`` uint8 of one of :data:`TEXTURE_KINDS`
    (``kind=None`` picks one at random)."""
    if kind is None:
        kind = TEXTURE_KINDS[int(rng.integers(len(TEXTURE_KINDS)))]
    if kind not in _KINDS:
        raise ValueError(f"texture kind must be one of {TEXTURE_KINDS}; got {kind!r}")
    image = _KINDS[kind](rng, size)
    contrast = rng.uniform(0.4, 1.0)  # keep some tables calm and others loud
    mean = image.reshape(-1, 3).mean(0)
    return np.clip(mean + (image - mean) * contrast, 0, 255).astype(np.uint8)


def add_distractors(
    rng: np.random.Generator, texture: np.ndarray, px_per_m: float, count: int
) -> np.ndarray:
    """Paint ``count`` flat object-like patches (polygons, ellipses, bars, rings) of 2-12 cm onto
    a copy of ``texture``: they look like objects in RGB but have no depth relief."""
    image = texture.copy()
    size = image.shape[0]
    for _ in range(count):
        colour = tuple(float(c) for c in random_colour(rng, saturation=(0.3, 1.0)))
        centre = rng.uniform(0.1, 0.9, 2) * size
        extent = rng.uniform(0.02, 0.12) * px_per_m
        shape = int(rng.integers(4))
        if shape == 0:  # convex polygon
            angles = np.sort(rng.uniform(0, 2 * math.pi, int(rng.integers(3, 8))))
            radii = extent / 2 * rng.uniform(0.5, 1.0, angles.size)
            pts = centre + np.stack([np.cos(angles), np.sin(angles)], 1) * radii[:, None]
            cv2.fillPoly(image, [np.round(pts).astype(np.int32)], colour, cv2.LINE_AA)
        elif shape == 1:  # ellipse
            axes = (int(extent / 2), int(extent / 2 * rng.uniform(0.3, 1.0)))
            cv2.ellipse(
                image,
                tuple(int(c) for c in centre),
                axes,
                rng.uniform(0, 180),
                0,
                360,
                colour,
                -1,
                cv2.LINE_AA,
            )
        elif shape == 2:  # bar
            phi = rng.uniform(0, math.pi)
            half = extent / 2 * np.array([math.cos(phi), math.sin(phi)])
            thickness = max(1, int(extent * rng.uniform(0.1, 0.35)))
            a, b = np.round(centre - half).astype(int), np.round(centre + half).astype(int)
            cv2.line(
                image,
                tuple(int(v) for v in a),
                tuple(int(v) for v in b),
                colour,
                thickness,
                cv2.LINE_AA,
            )
        else:  # ring
            thickness = max(1, int(extent * rng.uniform(0.05, 0.2)))
            cv2.circle(
                image,
                tuple(int(c) for c in centre),
                max(2, int(extent / 2)),
                colour,
                thickness,
                cv2.LINE_AA,
            )
    return image


def _saturated(rng: np.random.Generator, size: int) -> np.ndarray:
    """A strongly saturated uniform colour (saturation 0.7-1) with faint shading."""
    base = random_colour(rng, saturation=(0.7, 1.0))
    shade = 0.9 + 0.1 * _value_noise(rng, size, octaves=2)
    return np.clip(base * shade[..., None], 0, 255).astype(np.uint8)


def _dark(rng: np.random.Generator, size: int) -> np.ndarray:
    """A dark table (value 0.03-0.2: black, navy, dark wood) with faint noise."""
    hsv = [[[rng.uniform(0, 180), rng.uniform(0.0, 0.6) * 255, rng.uniform(0.03, 0.2) * 255]]]
    base = cv2.cvtColor(np.array(hsv, dtype=np.uint8), cv2.COLOR_HSV2RGB)[0, 0].astype(np.float64)
    shade = 0.8 + 0.4 * _value_noise(rng, size, octaves=3)
    return np.clip(base * shade[..., None], 0, 255).astype(np.uint8)


def _wood(rng: np.random.Generator, size: int) -> np.ndarray:
    """Wood grain: growth rings of a trunk seen from the side, warped by value noise, in two
    browns."""
    u, v = _rotated_coordinates(rng, size)
    rings = rng.uniform(size / 60, size / 15)
    warp = _value_noise(rng, size) * rng.uniform(2.0, 8.0) * rings
    ratio = rng.uniform(0.1, 0.4)  # grain stretched along the board
    phase = np.sqrt((v - size / 2) ** 2 + (ratio * u) ** 2) + warp
    grain = (0.5 + 0.5 * np.sin(2 * math.pi * phase / rings)) ** rng.uniform(1.0, 4.0)
    hue = rng.uniform(8, 20)  # OpenCV hue (0-180): orange-brown
    light = cv2.cvtColor(
        np.array(
            [[[hue, rng.uniform(0.35, 0.6) * 255, rng.uniform(0.55, 0.9) * 255]]], dtype=np.uint8
        ),
        cv2.COLOR_HSV2RGB,
    )[0, 0].astype(np.float64)
    return _blend(grain, light, light * rng.uniform(0.45, 0.75))


def _foam(rng: np.random.Generator, size: int) -> np.ndarray:
    """Packing foam: a grey, black, blue or pink base with fine cell speckle."""
    base = [(70, 70, 75), (25, 25, 28), (60, 90, 160), (230, 170, 190)][int(rng.integers(4))]
    cells = rng.normal(0.0, rng.uniform(0.06, 0.15), (size, size)).astype(np.float32)
    cells = np.asarray(cv2.GaussianBlur(cells, (0, 0), rng.uniform(0.6, 1.5)))
    shade = 1.0 + cells + 0.1 * (_value_noise(rng, size, octaves=2) - 0.5)
    return np.clip(np.array(base, dtype=np.float64) * shade[..., None], 0, 255).astype(np.uint8)


def _metal(rng: np.random.Generator, size: int) -> np.ndarray:
    """Brushed sheet metal: pale grey with streaks along one direction."""
    u, _ = _rotated_coordinates(rng, size)
    streaks = rng.random(size * 2).astype(np.float32)
    streaks = cv2.GaussianBlur(streaks[None], (0, 0), 1.5)[0]
    line = streaks[np.clip(u.astype(np.int64) + size // 2, 0, 2 * size - 1)]
    grey = rng.uniform(140, 210)
    weight = np.clip((line - line.min()) / max(float(np.ptp(line)), 1e-6), 0, 1)
    return _blend(weight, np.full(3, grey * 0.85), np.full(3, min(grey * 1.15, 255.0)))


STYLED_TABLES = dict(
    zip(STYLED_TABLE_NAMES, (_saturated, _dark, _wood, _foam, _metal), strict=True)
)
"""Table textures of realistic scenes (:class:`pegg.world.SceneStyle`), by name
(:data:`pegg.world.options.STYLED_TABLE_NAMES`); :data:`TABLE_STYLES` adds the
:data:`BACKGROUNDS`."""


def styled_texture(rng: np.random.Generator, size: int, style: str) -> np.ndarray:
    """A ``(size, size, 3)`` uint8 table texture of one of :data:`STYLED_TABLES`."""
    if style not in STYLED_TABLES:
        raise ValueError(f"table style must be one of {', '.join(STYLED_TABLES)}; got {style!r}")
    return STYLED_TABLES[style](rng, size)
