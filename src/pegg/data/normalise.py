"""Network input normalisation: the single source of truth (``docs/protocol.md`` section 5).

Training, evaluation, inference and the controller all build inputs with :func:`make_input`:

- depth (metres): subtract the image's mean, clip to ``[-1, 1]``;
- RGB (uint8): divide by 255, subtract the image's mean (one scalar over all pixels and channels);
- channel order: ``d`` = depth (1 channel), ``rgb`` = R, G, B (3), ``rgbd`` = depth, R, G, B (4).
"""

from __future__ import annotations

import numpy as np

from pegg.data.modalities import MODALITIES

__all__ = [
    "MODALITIES",
    "channel_names",
    "channels_for",
    "check_modality",
    "make_input",
    "needs_depth",
    "needs_rgb",
    "normalise_depth",
    "normalise_rgb",
]


def check_modality(modality: str) -> str:
    """Return ``modality`` if it is one of ``d``, ``rgb``, ``rgbd``; raise ``ValueError`` if not."""
    if modality not in MODALITIES:
        raise ValueError(
            f"unknown modality {modality!r}; expected one of: {', '.join(MODALITIES)} "
            "(d = depth, rgb = colour, rgbd = depth then colour)"
        )
    return modality


def channels_for(modality: str) -> int:
    """Number of input channels of ``modality``: ``d`` 1, ``rgb`` 3, ``rgbd`` 4."""
    return MODALITIES[check_modality(modality)]


def needs_depth(modality: str) -> bool:
    """Whether ``modality`` uses the depth image."""
    return "d" in check_modality(modality)


def needs_rgb(modality: str) -> bool:
    """Whether ``modality`` uses the colour image."""
    return "rgb" in check_modality(modality)


def normalise_depth(depth: np.ndarray) -> np.ndarray:
    """Depth ``(H, W)`` metres -> float32 ``(H, W)``: minus the image mean, clipped to [-1, 1]."""
    depth = np.asarray(depth, dtype=np.float32)
    if depth.ndim != 2:
        raise ValueError(f"depth must have shape (H, W); got {depth.shape}")
    return np.clip(depth - depth.mean(), -1.0, 1.0)


def normalise_rgb(rgb: np.ndarray) -> np.ndarray:
    """Colour ``(H, W, 3)`` uint8 -> float32 ``(3, H, W)``: ``/255`` minus the image's mean."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must have shape (H, W, 3); got {rgb.shape}")
    image = rgb.astype(np.float32) / 255.0
    image -= image.mean()
    return np.ascontiguousarray(image.transpose(2, 0, 1))


def channel_names(modality: str) -> tuple[str, ...]:
    """The input channels of ``modality`` in :func:`make_input`'s order (depth, then R, G, B)."""
    return (("depth",) if needs_depth(modality) else ()) + (
        ("red", "green", "blue") if needs_rgb(modality) else ()
    )


def make_input(depth: np.ndarray | None, rgb: np.ndarray | None, modality: str) -> np.ndarray:
    """Network input ``(C, H, W)`` float32 for ``modality`` from depth ``(H, W)`` (metres) and
    colour ``(H, W, 3)`` (uint8, RGB order); an image the modality does not use may be ``None``."""
    check_modality(modality)
    channels = []
    if needs_depth(modality):
        if depth is None:
            raise ValueError(f"modality {modality!r} needs a depth image; got None")
        channels.append(normalise_depth(depth)[None])
    if needs_rgb(modality):
        if rgb is None:
            raise ValueError(f"modality {modality!r} needs an RGB image; got None")
        channels.append(normalise_rgb(rgb))
    if len(channels) == 2 and channels[0].shape[1:] != channels[1].shape[1:]:
        raise ValueError(
            f"depth {channels[0].shape[1:]} and rgb {channels[1].shape[1:]} differ in size"
        )
    return np.concatenate(channels, axis=0)
