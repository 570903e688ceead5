"""Input sanity: cheap checks that catch the user mistakes that otherwise give confident, wrong
grasps without a word.

Each rule looks at a subsample of the frame or at the intrinsics alone (numpy and OpenCV on a
few thousand pixels, well under a millisecond on a 1280x720 frame) and returns one line that
says what looks wrong and what to change, or ``None``:

- ``depth_distance``: the median valid depth outside :data:`DEPTH_RANGE_M` (a tabletop camera
  sees its table 0.1-3 m away); the line names the power of ten that would bring it to a
  tabletop distance, i.e. the likely depth-scale slip (centimetre or metre depth read as
  millimetres, a scale of 0.01 where 0.001 was meant).
- ``principal_point``: ``(cx, cy)`` farther than :data:`CENTRE_TOLERANCE` of the image's size
  from its centre; it says whether ``cx`` and ``cy`` look swapped or look like the centre of
  an image of another resolution (and by what factor to scale the intrinsics).
- ``focal_aspect``: ``fx`` and ``fy`` more than 5 % apart where the values do not fit a frame
  resized from a sensor of a common aspect (4:3, 16:9 ...); it says when the swapped values
  would fit one (``fx`` and ``fy`` swapped).
- ``field_of_view``: the horizontal field of view ``2 atan(W / 2 fx)`` outside
  :data:`FIELD_OF_VIEW_DEG` (a focal length for another resolution).
- ``edge_alignment``: on a frame downsampled to about 128 pixels across, the depth edges and
  the colour edges should coincide; when they match best at an offset of several pixels, or
  not at all, the colour and depth are not registered images of one camera (depth not aligned
  to colour, or two cameras' images).

The colour order cannot be checked from a frame's pixels: what is red in one scene is blue in
another, and neither the synthetic worlds nor real tables give a hue statistic that holds. The
caller states it instead (``colour_order``, :data:`COLOUR_ORDERS`): ``rgb``, or ``bgr`` for an
image from ``cv2.imread`` / ``cv2.VideoCapture``, which is then reversed to R, G, B
(:func:`colour_as_rgb`). Colour given without an order is read as R, G, B after one
:class:`ColourOrderWarning` (:data:`COLOUR_ORDER_UNSTATED`), or refused in strict mode
(:func:`check_colour_order`). ``pegg-predict`` and the camera sources read files and messages
themselves, know their order and convert.

:func:`check_frame` runs the rules and returns their lines; ``strict=True`` raises
:class:`SanityError` (an :class:`~pegg.inference.errors.InputError`) with all of them instead.
:func:`warn_frame` gives them as warnings (``GraspPredictor.predict(..., sanity="warn")``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable

import cv2
import numpy as np

from pegg.camera import PinholeCamera, valid_depth
from pegg.inference.errors import InputError

__all__ = [
    "CENTRE_TOLERANCE",
    "COLOUR_ORDERS",
    "COLOUR_ORDER_UNSTATED",
    "DEPTH_RANGE_M",
    "FIELD_OF_VIEW_DEG",
    "MODES",
    "RULES",
    "ColourOrderWarning",
    "SanityError",
    "SanityWarning",
    "check_colour_order",
    "check_depth_distance",
    "colour_as_rgb",
    "check_edge_alignment",
    "check_field_of_view",
    "check_focal_aspect",
    "check_frame",
    "check_principal_point",
    "warn_frame",
]

DEPTH_RANGE_M = (0.1, 3.0)
"""The plausible median depth of a tabletop frame, metres."""
TABLETOP_M = (0.2, 2.0)
"""The distances a corrected depth scale should give (the suggestion's target), metres."""
CENTRE_TOLERANCE = 0.15
"""How far (a fraction of the image's width / height) the principal point may lie from the
image's centre."""
RESIZE_RATIOS = (1 / 4, 1 / 3, 1 / 2, 2 / 3, 3 / 4, 4 / 3, 3 / 2, 2.0, 3.0, 4.0)
"""Common ratios between image resolutions (the principal-point rule names the nearest)."""
FOCAL_ASPECT_TOLERANCE = 0.05
"""How much ``fx`` and ``fy`` may differ (a fraction)."""
FIELD_OF_VIEW_DEG = (25.0, 130.0)
"""The plausible horizontal field of view of a depth camera, degrees."""
COMMON_ASPECTS = (4 / 3, 16 / 9, 16 / 10, 3 / 2, 5 / 4)
"""Sensor aspects (width / height) against which a swap of ``fx`` and ``fy`` is recognised."""
EDGE_WIDTH_PX = 128
"""The edge-alignment rule's frame width after downsampling, pixels."""
EDGE_SHIFT_PX = 6
"""The largest offset (downsampled pixels, each way) the edge-alignment rule searches."""


class SanityError(InputError):
    """A frame or intrinsics that one of the sanity rules finds implausible (strict mode)."""

    kind = "input sanity"


class SanityWarning(UserWarning):
    """A line of a sanity rule, as a warning (:func:`warn_frame`)."""


class ColourOrderWarning(SanityWarning):
    """Colour given without its channel order (:data:`COLOUR_ORDER_UNSTATED`)."""


MODES = ("off", "warn", "strict")
"""What :func:`warn_frame` does with the rules' lines: nothing, warnings, an error."""
COLOUR_ORDERS = ("rgb", "bgr")
"""The channel orders a caller can state for a colour image (``colour_order``)."""
COLOUR_ORDER_UNSTATED = (
    "colour_order not given: the colour image is read as R, G, B; pass colour_order='rgb' to "
    "say so, or colour_order='bgr' for an image from cv2.imread or cv2.VideoCapture"
)
"""The line of colour given without ``colour_order`` (once per predictor in ``warn`` mode)."""


def check_colour_order(order: str | None, mode: str = "warn") -> str | None:
    """``order`` checked against :data:`COLOUR_ORDERS` (an :class:`InputError` naming them
    otherwise); ``None`` (not stated) gives :data:`COLOUR_ORDER_UNSTATED` unless ``mode`` is
    ``off``; a stated order gives ``None``."""
    if mode not in MODES:
        raise InputError(f"sanity={mode!r}: expected one of {', '.join(MODES)}")
    if order is not None and order not in COLOUR_ORDERS:
        raise InputError(f"colour_order={order!r}: expected one of {', '.join(COLOUR_ORDERS)}")
    return None if order is not None or mode == "off" else COLOUR_ORDER_UNSTATED


def colour_as_rgb(image: np.ndarray, order: str | None) -> np.ndarray:
    """``image`` ``(H, W, 3)`` in R, G, B order: reversed (a contiguous copy) for ``bgr``, as
    given for ``rgb`` or ``None``."""
    if order == "bgr":
        if image.ndim != 3 or image.shape[2] != 3:
            raise InputError(
                f"colour_order='bgr': expected an (H, W, 3) colour image, got shape {image.shape}"
            )
        return np.ascontiguousarray(image[..., ::-1])
    return image


def _valid_sample(depth: np.ndarray, points: int = 4000) -> np.ndarray:
    step = max(1, math.isqrt(depth.size // points))
    sample = depth[::step, ::step].ravel()
    return sample[valid_depth(sample)]


def check_depth_distance(depth: np.ndarray) -> str | None:
    """``depth_distance`` (module docstring): the median of the valid pixels of a regular
    subsample of about 4,000 pixels."""
    sample = _valid_sample(np.asarray(depth))
    if sample.size == 0:
        return None  # no valid pixel: the predictor's own error says so
    median = float(np.median(sample))
    low, high = DEPTH_RANGE_M
    if low <= median <= high:
        return None
    side = "far" if median > high else "near"
    line = (
        f"depth: the median depth is {median:.3g} m, implausibly {side} for a tabletop camera "
        f"(expected {low:g}-{high:g} m)"
    )
    for power in (1, 2, 3, -1, -2, -3):
        corrected = median / 10.0**power
        if TABLETOP_M[0] <= corrected <= TABLETOP_M[1]:
            factor = f"{10.0**power:g}x too large" if power > 0 else f"{10.0**-power:g}x too small"
            hint = {
                1: "e.g. 0.01 for millimetre depth, where 0.001 is right",
                3: "e.g. millimetre depth read as metres: give a depth scale of 0.001",
                -3: "e.g. depth in metres given a scale of 0.001: give 1",
                -1: "e.g. 0.0001 for millimetre depth, where 0.001 is right",
            }.get(power)
            how = f"divided by {10.0**power:g}" if power > 0 else f"times {10.0**-power:g}"
            return (
                f"{line}; {how} it would be {corrected:.3g} m: the depth scale looks {factor}"
                + (f" ({hint})" if hint else "")
            )
    return f"{line}; check the depth scale (metres per depth unit, 0.001 for millimetres)"


def check_principal_point(camera: PinholeCamera) -> str | None:
    """``principal_point`` (module docstring)."""
    width, height = camera.width, camera.height
    centre_x, centre_y = (width - 1) / 2, (height - 1) / 2
    dx, dy = abs(camera.cx - centre_x) / width, abs(camera.cy - centre_y) / height
    if dx <= CENTRE_TOLERANCE and dy <= CENTRE_TOLERANCE:
        return None
    line = (
        f"intrinsics: the principal point (cx {camera.cx:g}, cy {camera.cy:g}) lies far from the "
        f"centre ({centre_x:g}, {centre_y:g}) of the {width}x{height} frame"
    )
    if (
        abs(camera.cy - centre_x) / width <= CENTRE_TOLERANCE
        and abs(camera.cx - centre_y) / height <= CENTRE_TOLERANCE
    ):
        return f"{line}; cx and cy look swapped (cx is the column, cy the row)"
    scale_x, scale_y = (2 * camera.cx + 1) / width, (2 * camera.cy + 1) / height
    if scale_x > 0 and abs(scale_x / scale_y - 1) < 0.05:
        factor = 1 / scale_x  # this frame's size over the size the intrinsics are for
        factor = next((r for r in RESIZE_RATIOS if abs(factor / r - 1) < 0.03), factor)
        other = f"{round(width / factor)}x{round(height / factor)}"
        return (
            f"{line}; it is the centre of a {other} image: intrinsics for another resolution? "
            f"scale fx, fy, cx, cy by {factor:.4g} for this frame"
        )
    return f"{line}; check that the intrinsics are this camera's, for this image size"


def check_focal_aspect(camera: PinholeCamera) -> str | None:
    """``focal_aspect`` (module docstring). A sensor of square pixels imaged into a
    ``W x H`` frame has ``fx / fy = (W / H) / aspect``: focal lengths more than 5 % apart
    pass when the sensor's ``aspect`` they imply is a common one (:data:`COMMON_ASPECTS`: a
    frame resized to another aspect), are named as swapped when only the swapped values imply
    one, and are reported otherwise."""
    fx, fy = float(camera.fx), float(camera.fy)
    if abs(fx / fy - 1) <= FOCAL_ASPECT_TOLERANCE:
        return None
    frame_aspect = camera.width / camera.height

    def common(aspect: float) -> bool:
        return any(abs(aspect / a - 1) < 0.02 for a in COMMON_ASPECTS)

    if common(frame_aspect * fy / fx):
        return None
    line = (
        f"intrinsics: fx {fx:g} and fy {fy:g} differ by {100 * abs(fx / fy - 1):.0f} % (pixels "
        "are square on almost every camera)"
    )
    if common(frame_aspect * fx / fy):
        return (
            f"{line}; they look swapped: swapped, they are those of a "
            f"{frame_aspect * fx / fy:.3g}:1 sensor resized to {camera.width}x{camera.height} "
            "(fx is the focal length along the columns)"
        )
    return (
        f"{line}; check that the intrinsics are for this image, not one resized to another aspect"
    )


def check_field_of_view(camera: PinholeCamera) -> str | None:
    """``field_of_view`` (module docstring)."""
    fov = math.degrees(2 * math.atan(camera.width / (2 * float(camera.fx))))
    low, high = FIELD_OF_VIEW_DEG
    if low <= fov <= high:
        return None
    wider = "narrow" if fov < low else "wide"
    return (
        f"intrinsics: fx {camera.fx:g} gives a {camera.width}-pixel-wide frame a horizontal field "
        f"of view of {fov:.0f} degrees, implausibly {wider} for a depth camera (expected "
        f"{low:g}-{high:g}); are the intrinsics for another resolution? fx, fy, cx, cy scale with "
        "the image size"
    )


def _edges(image: np.ndarray) -> np.ndarray:
    gx = cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=3)
    return cv2.magnitude(gx, gy)


def check_edge_alignment(rgb: np.ndarray, depth: np.ndarray) -> str | None:
    """``edge_alignment`` (module docstring): the correlation (``cv2.matchTemplate``,
    normalised, means removed) of the depth-edge map with the colour-edge map over offsets of
    up to :data:`EDGE_SHIFT_PX` downsampled pixels each way. Frames whose depth has too few
    edges to tell (an empty table) pass."""
    height, width = depth.shape[:2]
    step = max(1, width // EDGE_WIDTH_PX)
    size = (width // step, height // step)
    grey = cv2.cvtColor(
        cv2.resize(rgb, size, interpolation=cv2.INTER_NEAREST), cv2.COLOR_RGB2GRAY
    ).astype(np.float32)
    small = cv2.resize(np.asarray(depth, np.float32), size, interpolation=cv2.INTER_NEAREST)
    valid = valid_depth(small)
    if valid.mean() < 0.5:
        return None
    median = float(np.median(small[valid]))
    small = np.where(valid, small, median).astype(np.float32)  # holes lie beside edges: kept
    depth_edges = _edges(small) / median  # 4 x a depth step as a fraction of the distance
    if (depth_edges > 0.05).mean() < 0.01:
        return None
    colour_edges = _edges(grey)
    m = EDGE_SHIFT_PX
    template = depth_edges[m:-m, m:-m]
    scores = cv2.matchTemplate(colour_edges, np.ascontiguousarray(template), cv2.TM_CCOEFF_NORMED)
    zero = float(scores[m, m])
    best = float(scores.max())
    row, col = np.unravel_index(int(np.argmax(scores)), scores.shape)
    offset = (int(row) - m, int(col) - m)
    if best >= 0.1 and (max(abs(offset[0]), abs(offset[1])) <= 1 or best - zero < 0.05):
        return None
    if best < 0.1:
        found = f"do not match at any offset up to {m * step} pixels (correlation {best:.2f})"
    else:
        found = (
            f"match best {offset[0] * step:+d} rows, {offset[1] * step:+d} columns apart "
            f"(correlation {best:.2f} there, {zero:.2f} in place)"
        )
    return (
        f"rgb/depth: the depth edges and the colour edges {found}; are they registered images "
        "of one camera? align the depth to the colour (e.g. RealSense's rs.align) before "
        "predicting"
    )


RULES: dict[str, Callable[..., str | None]] = {
    "depth_distance": lambda rgb, depth, camera: check_depth_distance(depth),
    "principal_point": lambda rgb, depth, camera: check_principal_point(camera),
    "focal_aspect": lambda rgb, depth, camera: check_focal_aspect(camera),
    "field_of_view": lambda rgb, depth, camera: check_field_of_view(camera),
    "edge_alignment": lambda rgb, depth, camera: check_edge_alignment(rgb, depth),
}
"""Every rule by name (module docstring), each ``(rgb, depth, camera) -> line or None``."""
_NEEDS = {
    "depth_distance": ("depth",),
    "principal_point": ("camera",),
    "focal_aspect": ("camera",),
    "field_of_view": ("camera",),
    "edge_alignment": ("rgb", "depth"),
}


def _is_camera(camera: PinholeCamera) -> bool:
    """Whether ``camera`` can be judged: positive finite focal lengths, a finite principal
    point and a frame of at least one pixel (anything else is refused by the intrinsics check,
    :class:`~pegg.inference.errors.IntrinsicsError`, which says what is wrong)."""
    values = (camera.fx, camera.fy, camera.cx, camera.cy)
    return (
        all(math.isfinite(float(v)) for v in values)
        and float(camera.fx) > 0
        and float(camera.fy) > 0
        and camera.width > 0
        and camera.height > 0
    )


def check_frame(
    rgb: np.ndarray | None,
    depth: np.ndarray | None,
    camera: PinholeCamera | None = None,
    strict: bool = False,
    skip: Iterable[str] = (),
) -> list[str]:
    """The lines of every rule of :data:`RULES` (but those in ``skip``) that finds the frame
    implausible: ``rgb`` ``(H, W, 3)`` uint8 R, G, B, ``depth`` ``(H, W)`` z-depth metres,
    ``camera`` its intrinsics (a rule whose input is ``None`` is not run). ``strict``: raise
    :class:`SanityError` with all the lines instead of returning them."""
    skip = set(skip)
    unknown = skip - set(RULES)
    if unknown:
        raise InputError(
            f"skip: unknown rule(s) {', '.join(sorted(unknown))}; rules: {', '.join(RULES)}"
        )
    if camera is not None and not _is_camera(camera):
        camera = None  # not a camera at all: the intrinsics check names what is wrong
    given = {"rgb": rgb, "depth": depth, "camera": camera}
    lines = []
    for name, rule in RULES.items():
        if name in skip or any(given[n] is None for n in _NEEDS[name]):
            continue
        line = rule(rgb, depth, camera)
        if line is not None:
            lines.append(line)
    if strict and lines:
        raise SanityError("; ".join(lines))
    return lines


def warn_frame(
    rgb: np.ndarray | None,
    depth: np.ndarray | None,
    camera: PinholeCamera | None,
    mode: str = "warn",
) -> list[str]:
    """:func:`check_frame` by ``mode`` (:data:`MODES`): ``off`` runs nothing, ``warn`` gives
    each line as a :class:`SanityWarning`, ``strict`` raises :class:`SanityError`; the lines."""
    if mode not in MODES:
        raise InputError(f"sanity={mode!r}: expected one of {', '.join(MODES)}")
    if mode == "off":
        return []
    lines = check_frame(rgb, depth, camera, strict=mode == "strict")
    for line in lines:
        warnings.warn(line, SanityWarning, stacklevel=3)
    return lines
