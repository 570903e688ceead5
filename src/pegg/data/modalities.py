"""The input modalities and their channel counts, as plain data without imports, so that a
command can list them in its ``--help`` before it loads numpy or torch (the channel order and
the normalisation: :mod:`pegg.data.normalise`)."""

from __future__ import annotations

__all__ = ["DEPTH_KINDS", "MODALITIES"]

MODALITIES: dict[str, int] = {"d": 1, "rgb": 3, "rgbd": 4}
"""Modality -> network input channels: depth, colour, or depth then colour."""
DEPTH_KINDS = ("perfect", "stereo")
"""What a frame's depth image is: the renderer's exact depth, or a stereo-like sensor's (noise
and holes)."""
