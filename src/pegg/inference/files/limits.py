"""Bounds on the work one frame may ask for, checked before anything is allocated.

Memory, not time, sets them (measured with ``resource.getrusage`` on this project's networks):

- a frame costs about 20 bytes a pixel on the way through (the decoded colour, the depth in
  float32 and its hole mask, the plane fit's samples), so :data:`MAX_FRAME_PIXELS` (64 Mpx, e.g.
  8192 x 8192; a 1280 x 720 camera frame is 0.9 Mpx) keeps a frame near 1.3 GB;
- the frame resampled to the network's metres per pixel costs about as much per pixel, and
  :data:`MAX_CANVAS_PIXELS` bounds it the same way (a wrong focal length or depth scale asks for
  a canvas hundreds of times the frame: ``fx = 1`` would be 130 times wider);
- the network needs about 1 kB a pixel of its input (PEGG-Net, batch 1, fp32: 1.0-1.1 kB;
  GR-ConvNet 0.55-0.6 kB), so :data:`MAX_TILES` network inputs of 224 x 224 pixels keep one
  frame's inference near 12 GB at most.

A frame or canvas past a bound is one :class:`~pegg.inference.errors.InputError` line naming
what was asked, the bound and what to change; ``pegg-predict --max-megapixels`` raises the
frame and canvas bounds for a user who has the memory.
"""

from __future__ import annotations

import struct
from pathlib import Path

from pegg.inference.errors import InputError

__all__ = [
    "MAX_CANVAS_PIXELS",
    "MAX_FRAME_PIXELS",
    "MAX_TILES",
    "check_canvas",
    "check_frame_pixels",
    "check_image_file",
    "header_size",
    "set_max_megapixels",
]

MAX_FRAME_PIXELS = 64 * 2**20
"""The largest frame (pixels) a prediction takes: about 1.3 GB on its way through."""
MAX_CANVAS_PIXELS = 64 * 2**20
"""The largest frame resampled to the network's scale (pixels)."""
MAX_TILES = 256
"""The most network inputs one frame may need."""

_bound = {"pixels": MAX_FRAME_PIXELS}


def set_max_megapixels(megapixels: float) -> None:
    """Set the frame and canvas bound of this process (``pegg-predict --max-megapixels``)."""
    if not megapixels > 0:
        raise InputError(f"--max-megapixels {megapixels}: expected a number > 0")
    _bound["pixels"] = int(megapixels * 2**20)


def _megapixels(pixels: float) -> str:
    return f"{pixels / 2**20:.1f} Mpx"


def check_frame_pixels(
    height: int, width: int, what: str = "the frame", limit: int | None = None
) -> None:
    """Refuse a frame of more than ``limit`` pixels (default: the bound set, module docstring)."""
    limit = _bound["pixels"] if limit is None else limit
    if int(height) * int(width) > limit:
        raise InputError(
            f"{what}: {width}x{height} ({_megapixels(height * width)}) is larger than the "
            f"{_megapixels(limit)} a frame may have; downscale it (and its intrinsics), or "
            "raise the bound with --max-megapixels if this machine has the memory"
        )


def check_canvas(
    height: int,
    width: int,
    tiles: int,
    factor: float,
    m_per_px: float,
    limit: int | None = None,
) -> None:
    """Refuse a resampled frame of more than ``limit`` pixels or more than :data:`MAX_TILES`
    network inputs. ``factor``: how many canvas pixels a frame pixel becomes (per side);
    ``m_per_px``: the frame's metres per pixel at the plane, which is what is wrong when the
    factor is absurd (a focal length or depth scale off by a large factor)."""
    limit = _bound["pixels"] if limit is None else limit
    pixels = int(height) * int(width)
    if pixels <= limit and tiles <= MAX_TILES:
        return
    asked = (
        f"{width}x{height} ({_megapixels(pixels)})"
        if pixels > limit
        else f"{tiles} network inputs (at most {MAX_TILES})"
    )
    raise InputError(
        f"intrinsics/depth scale: resampling this frame to the network's scale asks for "
        f"{asked}: one frame pixel would span {m_per_px * 1000:.3g} mm at the table, "
        f"{factor:.3g} network pixels a side; check fx/fy (pixels) and --depth-scale (metres "
        "per depth unit), or give a --roi around the objects"
    )


def header_size(path: Path) -> tuple[int, int] | None:
    """``(height, width)`` of a PNG, JPEG, TIFF or NPY file from its header, without decoding
    it; ``None`` when the header is not one of those (the decoder then decides)."""
    try:
        with open(path, "rb") as f:
            head = f.read(64 * 1024)
    except OSError:
        return None
    try:
        if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
            width, height = struct.unpack(">II", head[16:24])
            return height, width
        if head[:2] == b"\xff\xd8":
            return _jpeg_size(head)
        if head[:4] in (b"II*\x00", b"MM\x00*"):
            return _tiff_size(path, head)
        if head[:6] == b"\x93NUMPY":
            return _npy_size(path)
    except (struct.error, ValueError, IndexError):
        return None
    return None


def _jpeg_size(head: bytes) -> tuple[int, int] | None:
    at = 2
    while at + 9 < len(head):
        if head[at] != 0xFF:
            return None
        marker = head[at + 1]
        length = struct.unpack(">H", head[at + 2 : at + 4])[0]
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            height, width = struct.unpack(">HH", head[at + 5 : at + 9])
            return height, width
        at += 2 + length
    return None


def _tiff_size(path: Path, head: bytes) -> tuple[int, int] | None:
    order = "<" if head[:2] == b"II" else ">"
    with open(path, "rb") as f:
        offset = struct.unpack(order + "I", head[4:8])[0]
        f.seek(offset)
        count = struct.unpack(order + "H", f.read(2))[0]
        entries = f.read(12 * count)
    size: dict[int, int] = {}
    for i in range(count):
        tag, kind, _, value = struct.unpack(order + "HHI4s", entries[12 * i : 12 * i + 12])
        if tag in (256, 257):  # ImageWidth, ImageLength: SHORT (3) or LONG (4)
            fmt = order + ("H" if kind == 3 else "I")
            size[tag] = struct.unpack(fmt, value[: struct.calcsize(fmt)])[0]
    return (size[257], size[256]) if len(size) == 2 else None


def _npy_size(path: Path) -> tuple[int, int] | None:
    import numpy as np

    with open(path, "rb") as f:
        version = np.lib.format.read_magic(f)
        read = (
            np.lib.format.read_array_header_1_0
            if version == (1, 0)
            else np.lib.format.read_array_header_2_0
        )
        shape, _, _ = read(f)
    return (int(shape[0]), int(shape[1])) if len(shape) >= 2 else None


def check_image_file(path: Path, limit: int | None = None) -> None:
    """Refuse an image file whose header promises more than ``limit`` pixels, before decoding."""
    size = header_size(path)
    if size is not None:
        check_frame_pixels(*size, what=str(path), limit=limit)
