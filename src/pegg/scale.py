"""The scale a network was trained at: metres per network-input pixel at the grasp plane.

A grasp network learns objects at one size in pixels. :class:`TrainingScale` records the
metres that one pixel of the network's input covered on the table (the grasp plane) in its
training data, nominal and range, so that inference can resample any camera's frame to it
(:mod:`pegg.inference.metric.tiling`). It is derived from the training data:

- **synthetic sets** (:func:`synthetic_scale`): from their ``camera.json`` (``fx`` pixels, the
  camera's height above the table) and the generation's camera heights and tilt (styled sets,
  whose field of view varies per scene: from each scene's recorded metres per pixel and tilt,
  the median nominal and the scenes' range); a pixel of the
  image at z-depth ``z`` covers ``z / fx`` metres, times ``image side / input_size`` for the
  Jacquard layout (the whole image is resized to the input) and times 1 for the Cornell layout
  (native crops, no resize). The range spans the lowest camera to the highest one tilted the
  most (the table's z-depth at the image centre is ``height / cos(tilt)``).
- **Cornell** (:func:`cornell_scale`), nominal: Jiang, Moseson and Saxena, "Efficient grasping
  from RGBD images: learning using a new rectangle representation", ICRA 2011 (the Cornell
  grasping dataset): a Kinect-type camera about 0.6-0.7 m above the table, 640x480 at about
  57 degrees horizontal field of view (``fx = 320 / tan(28.5 deg) = 589 px``), and the lineage
  trains on native 224/300 px crops (no resize): 0.65 m / 589 px = 1.10 mm per pixel (1.02 to
  1.19).
- **Jacquard** (:func:`jacquard_scale`), nominal, an ASSUMPTION: Depierre, Dellandrea and Chen,
  "Jacquard: a large scale dataset for robotic grasp detection", IROS 2018, render each object
  in 1024x1024 images but state no camera distance or focal length that we could find; we take
  the rendered view to cover a 0.5 m square of the table (0.4 to 0.6 m), i.e. 0.49 mm per
  image pixel, times ``1024 / input_size`` after the lineage's whole-image resize (2.23 mm per
  input pixel at 224). Replace it when a documented value is known.

The zoom augmentation of training (``docs/protocol.md`` section 4, crop fraction 0.5-1.0)
additionally showed the network its data at down to half these metres per pixel; the range
here is the data's, without it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from pegg.errors import UserError

__all__ = [
    "CORNELL_FX",
    "CORNELL_HEIGHTS_M",
    "JACQUARD_SIDE_PX",
    "JACQUARD_VIEW_M",
    "SCALE_KEY",
    "ScaleError",
    "TrainingScale",
    "cornell_scale",
    "jacquard_scale",
    "nominal_scale",
    "synthetic_scale",
]

SCALE_KEY = "pegg_scale"
"""The entry holding a :class:`TrainingScale` in checkpoints, export metadata and model cards."""

CORNELL_HEIGHTS_M = (0.6, 0.7)
"""Cornell's nominal camera height above the table, metres (Jiang et al. 2011; module doc)."""
CORNELL_FX = 320.0 / math.tan(math.radians(57.0 / 2))
"""Cornell's nominal focal length, pixels: a Kinect-type 640x480 camera at 57 degrees hfov."""
JACQUARD_SIDE_PX = 1024
"""Jacquard's image side, pixels (``docs/protocol.md`` section 3)."""
JACQUARD_VIEW_M = (0.4, 0.5, 0.6)
"""ASSUMED side of the table square a Jacquard image covers, metres: min, nominal, max."""


class ScaleError(UserError, ValueError):
    """A training scale that cannot be: not positive, or a range that does not hold it."""

    kind = "scale error"


@dataclass(frozen=True)
class TrainingScale:
    """Metres per network-input pixel at the grasp plane: ``m_per_px`` nominal, ``min_m_per_px``
    to ``max_m_per_px`` the training data's range, ``source`` where they come from."""

    m_per_px: float
    min_m_per_px: float
    max_m_per_px: float
    source: str

    def __post_init__(self) -> None:
        values = (self.min_m_per_px, self.m_per_px, self.max_m_per_px)
        if not all(isinstance(v, int | float) and math.isfinite(v) and v > 0 for v in values):
            raise ScaleError(f"training scale {values}: expected positive metres per pixel")
        if not self.min_m_per_px <= self.m_per_px <= self.max_m_per_px:
            raise ScaleError(
                f"training scale {self.m_per_px:g} m/px lies outside its range "
                f"{self.min_m_per_px:g}-{self.max_m_per_px:g} m/px"
            )

    @classmethod
    def given(cls, m_per_px: float, source: str = "given") -> TrainingScale:
        """A scale known only as one value (e.g. ``pegg-import --scale``): range = value."""
        if not isinstance(m_per_px, int | float) or not m_per_px > 0:
            raise ScaleError(f"scale {m_per_px!r}: expected metres per pixel > 0 (e.g. 0.0011)")
        return cls(float(m_per_px), float(m_per_px), float(m_per_px), source)

    def to_json(self) -> dict[str, Any]:
        """``m_per_px``, ``min_m_per_px``, ``max_m_per_px`` (metres per input pixel), ``source``."""
        return asdict(self)

    @classmethod
    def from_json(cls, data: Any, where: str = "scale") -> TrainingScale:
        """The scale of a :meth:`to_json` dict; :class:`ScaleError` naming ``where`` otherwise."""
        fields = ("m_per_px", "min_m_per_px", "max_m_per_px")
        if not isinstance(data, Mapping) or any(k not in data for k in fields):
            raise ScaleError(
                f"{where}: expected an object with {', '.join(fields)} (metres per pixel) and "
                f"source; got {data!r}"
            )
        try:
            m_per_px, low, high = (float(data[k]) for k in fields)
            return cls(m_per_px, low, high, str(data.get("source", "")))
        except (TypeError, ValueError) as error:
            raise ScaleError(f"{where}: {error}") from None

    def describe(self) -> str:
        """E.g. ``1.10 mm/px (1.02-1.19 mm/px; Cornell nominal ...)``."""
        mm = [1000 * v for v in (self.m_per_px, self.min_m_per_px, self.max_m_per_px)]
        return f"{mm[0]:.3g} mm/px ({mm[1]:.3g}-{mm[2]:.3g} mm/px; {self.source})"


def _from_distances(
    distances_m: tuple[float, float], fx: float, factor: float, source: str
) -> TrainingScale:
    """The scale of images at z-depths ``distances_m`` (min, max) with focal length ``fx``
    pixels, ``factor`` image pixels per input pixel; nominal = the middle of the range."""
    lo, hi = (d / fx * factor for d in distances_m)
    return TrainingScale((lo + hi) / 2, lo, hi, source)


def synthetic_scale(
    camera: Mapping[str, Any],
    fmt: str,
    input_size: int,
    heights_m: Sequence[float] | None = None,
    tilt_deg: float = 0.0,
) -> TrainingScale:
    """The scale of a synthetic set (module docstring) from its ``camera.json`` contents
    (``fx``, ``width``, ``height`` pixels; ``camera_height_m``), layout ``fmt`` (``jacquard``:
    the whole square image resized to ``input_size``; ``cornell``: native crops), and the
    generation's per-scene camera ``heights_m`` (min, max; ``None``: the camera's own) and
    largest ``tilt_deg``."""
    factor = (
        min(int(camera["width"]), int(camera["height"])) / input_size if fmt == "jacquard" else 1
    )
    if camera.get("scenes"):
        return _from_scene_records(camera, fmt, input_size, factor)
    fx = float(camera["fx"])
    own = float(camera["camera_height_m"])
    lo, hi = heights_m if heights_m is not None else (own, own)
    far = hi / math.cos(math.radians(tilt_deg))
    views = f"camera {lo:g}-{hi:g} m" + (f", tilt <= {tilt_deg:g} deg" if tilt_deg else "")
    source = (
        f"synthetic {fmt} set: camera.json fx {fx:.1f} px, {views}, "
        f"{camera['width']}x{camera['height']} px -> {input_size} px input"
    )
    return _from_distances((lo, far), fx, factor, source)


def _from_scene_records(
    camera: Mapping[str, Any], fmt: str, input_size: int, factor: float
) -> TrainingScale:
    """The scale of a styled set from its per-scene records (``camera.json`` ``scenes``: each
    scene's ``metres_per_pixel`` at the table and ``tilt_deg``; fields of view differ per
    scene, so the format camera's ``fx`` does not hold): the range spans the scenes, the
    nominal value is their median."""
    values = sorted(
        float(r["metres_per_pixel"])
        / math.cos(math.radians(float(r.get("tilt_deg", 0.0))))
        * factor
        for r in camera["scenes"]
    )
    middle = len(values) // 2
    median = values[middle] if len(values) % 2 else (values[middle - 1] + values[middle]) / 2
    source = (
        f"synthetic {fmt} set: camera.json per-scene metres per pixel of {len(values)} scenes "
        f"(median), {camera['width']}x{camera['height']} px -> {input_size} px input"
    )
    return TrainingScale(median, values[0], values[-1], source)


def cornell_scale() -> TrainingScale:
    """Cornell's nominal scale (module docstring): native crops, no resize."""
    return _from_distances(
        CORNELL_HEIGHTS_M,
        CORNELL_FX,
        1.0,
        "Cornell nominal: Kinect-type camera 0.6-0.7 m above the table, 640x480 at 57 deg "
        "hfov, native crops (Jiang et al., ICRA 2011)",
    )


def jacquard_scale(input_size: int) -> TrainingScale:
    """Jacquard's nominal scale at ``input_size`` (module docstring; an assumption)."""
    lo, mid, hi = (side / input_size for side in JACQUARD_VIEW_M)
    return TrainingScale(
        mid,
        lo,
        hi,
        f"Jacquard nominal (assumed): a 1024x1024 render covers a {JACQUARD_VIEW_M[1]:g} m "
        f"square ({JACQUARD_VIEW_M[0]:g}-{JACQUARD_VIEW_M[2]:g}), resized to {input_size} px "
        "(Depierre et al., IROS 2018, give no camera distance)",
    )


def nominal_scale(dataset: str, input_size: int) -> TrainingScale:
    """The nominal scale of a network trained on ``dataset`` (``cornell`` or ``jacquard``)."""
    if dataset == "cornell":
        return cornell_scale()
    if dataset == "jacquard":
        return jacquard_scale(input_size)
    raise ScaleError(f"dataset {dataset!r}: nominal scales are known for cornell and jacquard")
