"""Grasps at the network's training scale on any camera: metric-scale tiled prediction.

Given the frame's intrinsics, :func:`predict_metric`

1. fits the working plane to the whole frame's depth, skipping its holes
   (:func:`pegg.inference.metric.plane.fit_plane`), unless it is given (a robot that knows its
   camera's pose knows the table's plane: :class:`pegg.control.ClosedLoopGrasper`);
2. resamples the region (the frame, a ``roi`` or a workspace mask's box) so that one pixel
   covers the network's training metres per pixel (:class:`pegg.scale.TrainingScale`) at the
   plane's z-depth under the region's centre (:mod:`pegg.inference.metric.tiling`);
   (depth holes are filled on the resampled canvas: :func:`_depth_canvas`);
3. normalises the canvas as one image (``pegg.data.normalise.make_input``) and runs it through
   the fully convolutional network in one pass (its sides padded to the network's stride
   with the frame around the region); only a canvas above ``pass_pixels`` is covered by
   overlapping tiles of the network's input (every point of the region lies
   ``min_distance`` pixels inside some tile, where peaks are allowed), run in batches;
4. decodes them with :func:`pegg.detection.predict_grasps`, maps them back to frame pixels
   (the exact inverse of step 2), keeps those centred in the region, gives each its camera-frame
   centre (the median depth of the 5 x 5 window, :func:`pegg.camera.window_depths`) and its
   opening and jaw size in metres (``px * depth / fx``), and suppresses grasps closer than
   ``separation_m`` on the same object (greedily, best first; objects are the connected
   components of the height map, :func:`pegg.executability.object_labels`, so grasps on two
   objects that separate in the depth never suppress each other).

Grasps are spaced by ``separation_m`` (default the gripper's jaw width, 20 mm): peaks of a
tile at least that far apart in input pixels (``round(separation_m / m_per_px)``, at least 1),
and the same in metres across tiles; ``separation_m=None`` spaces them by ``min_distance``
input pixels instead. A peak may not lie within that spacing of a tile's border, so the
canvas is padded by it on every side (:meth:`pegg.inference.metric.tiling.Tiling.plan`): the search
covers the region up to its edges, the frame's and the workspace mask's.

With ``jaws`` (a :class:`pegg.inference.metric.jaws.JawCheck`; :class:`GraspPredictor` passes the
default one unless told not to) step 4 first checks every candidate's fingers against the depth
frame (:func:`pegg.inference.metric.jaws.check_jaws`): openings widen until both fingers come down
beside the object, and grasps that cannot be executed are dropped, so that the next peak takes
their place. With ``checks`` (a :class:`pegg.executability.Checks`; :class:`GraspPredictor`
passes the default one unless told not to) the survivors then pass the executability checks
(:func:`pegg.executability.check_grasps`: finger footprints, palm, antipodal contacts,
clearance), each rejection counted by its rule (``counts["exec_<reason>"]``); each candidate
is also tried turned about its centre by ``turns_deg`` (15 and 30 degrees either way: the
network's angle is a regression, and a contact just outside the friction cone is often inside
it a little further round), a turned one ranked :data:`TURN_PENALTY` lower per 15 degrees so
that the network's own angle wins where both are executable; and slid by ``slide_m`` (25 mm)
either way along its jaw direction (a parallel grasp beside it on a long object), ranked after
every executable candidate at a centre the network proposed (:data:`SLIDE_PENALTY`), to fill
the places of ``k`` distinct grasps the network's peaks leave. Before the slides, while fewer
than ``k`` distinct grasps are executable, up to ``fill`` more candidates per pass come from
the quality map's best pixels rather than only its peaks (:func:`pegg.detection.spread_grasps`:
above ``fill_threshold``, spaced by :data:`FILL_SPACING` times the peaks' spacing; a quality
ridge along a long object or a broad plateau has one peak but room for several grasps), those
within the spacing of a grasp already kept on the same object left out, each tried at its own
angle and the turns and ranked by its quality like the network's own candidates. The
executable ones are ranked by :func:`pegg.executability.ranking_score` (the network's quality,
near ties ordered by the geometric margins, ``ranking_weight``). Each tile then gives
``max(4 k, k + 8)`` candidates instead of ``k``. The ranking without either check (the
network's openings alone, from the same candidates) is kept beside it
(:attr:`~pegg.inference.result.Prediction.unchecked`).

``depth_input="height"`` gives the network, instead of the z-depth, each point's distance
from the camera along the plane's normal (its height above the plane, up to a constant that
the normalisation removes): the input of a camera looking straight down, whatever the camera's
tilt. The two inputs agree for top-down cameras (``docs/scale.md``); tilted cameras are
unmeasured.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from pegg.camera import PinholeCamera, valid_depth, window_depths
from pegg.data.normalise import make_input, needs_depth, needs_rgb
from pegg.detection import MIN_DISTANCE_PX, THRESHOLD, detect_outputs, spread_grasps
from pegg.executability import (
    RANKING_WEIGHT,
    Checks,
    GripperBody,
    check_grasps,
    object_labels,
    ranking_score,
)
from pegg.geometry import Grasps, wrap_angle
from pegg.inference.errors import InputError, IntrinsicsError
from pegg.inference.files.images import apply_depth_holes, check_frame_size
from pegg.inference.files.limits import check_canvas, check_frame_pixels
from pegg.inference.metric.jaws import JawCheck, check_jaws
from pegg.inference.metric.plane import Plane, fit_plane
from pegg.inference.metric.tiling import (
    MAX_PASS_PIXELS,
    Tiling,
    check_region,
    resample,
    run_passes,
    suppress,
)
from pegg.inference.options import DEPTH_INPUTS
from pegg.inference.result import MetricFields, Prediction
from pegg.models import GraspMaps
from pegg.scale import TrainingScale

__all__ = [
    "DEPTH_INPUTS",
    "FILL",
    "FILL_SPACING",
    "FILL_THRESHOLD",
    "METRIC_STAGES",
    "SEPARATION_M",
    "SLIDE_M",
    "TURNS_DEG",
    "check_intrinsics",
    "predict_metric",
]

SEPARATION_M = GripperBody().jaw_m
"""The default spacing of grasps (metres): the gripper's jaw width."""
TURNS_DEG = (0.0, 15.0, -15.0, 30.0, -30.0)
"""With the executability checks, the turns (degrees) each candidate is also tried at."""
TURN_PENALTY = 0.02
"""Quality taken off a turned candidate's ranking per 15 degrees of turn: the network's own
angle wins where both are executable."""
SLIDE_M = 1.25 * SEPARATION_M
"""With the executability checks, how far each candidate is also slid along its jaw direction
(metres): a parallel grasp beside it, just beyond the suppression distance."""
SLIDE_STEPS = (1.0, -1.0)
"""The slides tried, in multiples of ``slide_m`` (either way along the jaw direction)."""
SLIDE_PENALTY = 1.0
"""Quality taken off a slid candidate's ranking: slid candidates only fill the places left
after every executable candidate at a centre the network proposed."""
FILL = 40
"""With the executability checks, while fewer than ``k`` distinct grasps are executable, the
most candidates of a pass also taken at its quality map's best pixels rather than only its
peaks (:func:`pegg.detection.spread_grasps`, spaced by :data:`FILL_SPACING`)."""
FILL_SPACING = 0.5
"""Their spacing, in multiples of the peaks': denser than the grasps kept, so that the checks
and the suppression in metres choose among them (on the transfer sets 0.5 found more
plausible grasps than 0.75, 1 or 1.25, ``docs/scale.md``)."""
FILL_THRESHOLD = 0.1
"""The lowest quality of those candidates (half the peaks' :data:`pegg.detection.THRESHOLD`)."""
METRIC_STAGES = ("plane", "resample", "tiles", "network", "merge")
"""The timed stages of :func:`predict_metric`: hole filling and plane fit, resampling to the
network's scale, normalising the canvas and cutting its passes (one, or tiles), the network,
decoding and merging the grasps."""


def check_intrinsics(camera: PinholeCamera, shape: tuple[int, int]) -> PinholeCamera:
    """``camera`` if it can describe a frame of ``shape`` (H, W): focal lengths > 0, the
    principal point inside the frame, the same image size; else :class:`IntrinsicsError`."""
    height, width = int(shape[0]), int(shape[1])
    fx, fy, cx, cy = (float(v) for v in (camera.fx, camera.fy, camera.cx, camera.cy))
    if not (math.isfinite(fx) and math.isfinite(fy) and fx > 0 and fy > 0):
        raise IntrinsicsError(f"intrinsics fx {fx:g}, fy {fy:g}: focal lengths must be > 0 px")
    if not (0 <= cx <= width - 1 and 0 <= cy <= height - 1):
        raise IntrinsicsError(
            f"intrinsics principal point (cx {cx:g}, cy {cy:g}) lies outside the "
            f"{width}x{height} frame"
        )
    if (int(camera.height), int(camera.width)) != (height, width):
        raise IntrinsicsError(
            f"intrinsics describe a {camera.width}x{camera.height} image but the frame is "
            f"{width}x{height}"
        )
    return camera


def _network_depth(depth: np.ndarray, camera: PinholeCamera, plane: Plane, kind: str) -> np.ndarray:
    """The depth channel's source (module docstring): z-depth or distance along the normal."""
    if kind == "depth":
        return depth
    rows, cols = np.indices(depth.shape)
    return (camera.back_project(rows, cols, depth) @ plane.normal).astype(np.float32)


def _depth_canvas(
    depth: np.ndarray,
    valid: np.ndarray,
    camera: PinholeCamera,
    plane: Plane,
    tiling: Tiling,
    kind: str,
    holes: str = "fill",
) -> np.ndarray:
    """The depth channel on the tiling's canvas, holes treated there: the valid pixels are
    resampled with their weights (a canvas pixel mostly of holes is a hole) and the canvas's
    holes inpainted (``holes="fill"``, :func:`~pegg.inference.files.images.apply_depth_holes`) or
    left at zero (``keep``: :mod:`pegg.data.holes`), at the network's scale instead of the
    frame's (the same for the Python API and ``pegg-predict``)."""
    if valid.all():
        canvas = resample(depth, tiling, True)
    else:
        valid_f = valid.astype(np.float32)
        weighted = cv2.merge([np.where(valid, depth, 0.0).astype(np.float32), valid_f])
        summed, weight = cv2.split(resample(weighted, tiling, True))
        canvas = np.where(weight > 0.5, summed / np.maximum(weight, 1e-6), 0.0)
        canvas = apply_depth_holes(canvas.astype(np.float32), holes)
    canvas = _table_beyond_frame(canvas, depth.shape, camera, plane, tiling)
    if holes == "keep" and kind == "height" and not valid.all():  # a hole has no height
        height = _network_depth(canvas, tiling.camera(camera), plane, kind)
        return np.where(canvas > 0, height, 0.0).astype(np.float32)
    return _network_depth(canvas, tiling.camera(camera), plane, kind)


def _table_beyond_frame(
    canvas: np.ndarray,
    shape: tuple[int, ...],
    camera: PinholeCamera,
    plane: Plane,
    tiling: Tiling,
) -> np.ndarray:
    """The depth canvas with its pixels beyond the frame (the pad around a region at the
    frame's edge) set to the table plane's depth: the network sees empty table there, not
    the frame's border smeared outwards (an object cut by the edge keeps its extent)."""
    grid = np.indices(canvas.shape[:2])
    v, u = grid[0], grid[1]
    rows, cols = tiling.to_frame(v, u)
    beyond = (rows < -0.5) | (rows > shape[0] - 0.5) | (cols < -0.5) | (cols > shape[1] - 0.5)
    if not beyond.any():
        return canvas
    table = np.asarray(plane.depth_at(tiling.camera(camera), v[beyond], u[beyond]))
    out = canvas.copy()
    out[beyond] = table.astype(out.dtype)
    return out


def _turned(
    cand: Grasps,
    quality: np.ndarray,
    z: np.ndarray,
    centres: np.ndarray,
    groups: np.ndarray,
    turns_deg: tuple[float, ...],
) -> tuple[Grasps, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The candidates once per turn (angles turned about their centres, wrapped), their
    ranking prior (quality less :data:`TURN_PENALTY` per 15 degrees) and their depths,
    camera-frame centres and object labels, block after block in the order of ``turns_deg``."""
    turns = np.asarray(turns_deg, dtype=np.float64)
    n = len(cand)

    def tiled(values: np.ndarray) -> np.ndarray:
        return np.concatenate([values] * len(turns))

    angles = wrap_angle(tiled(cand.angles) + np.repeat(np.radians(turns), n))
    quality_all = tiled(np.asarray(cand.quality))
    turned = Grasps(
        tiled(cand.centres), angles, tiled(cand.openings), tiled(cand.jaws), quality_all
    )
    prior = tiled(quality) - TURN_PENALTY * np.repeat(np.abs(turns) / 15.0, n)
    return turned, prior, tiled(z), tiled(centres), tiled(groups)


def _slid(
    cand: Grasps,
    prior: np.ndarray,
    depth: np.ndarray,
    camera: PinholeCamera,
    plane: Plane,
    labels: np.ndarray,
    slide_m: float,
    rest: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> tuple[Grasps, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The candidates, then each slid by ``slide_m`` either way along its jaw direction (a
    parallel grasp beside it on the same object), ranked :data:`SLIDE_PENALTY` lower, with
    their depths, camera-frame centres and object labels."""
    z0, centres0, groups0 = rest
    across = np.stack([np.cos(cand.angles), np.sin(cand.angles)], axis=1)
    parts = [(cand.centres, prior, z0, centres0, groups0)]
    height, width = depth.shape
    for side in SLIDE_STEPS:
        moved = cand.centres + side * slide_m * (camera.fx / z0)[:, None] * across
        rows, cols = moved[:, 0], moved[:, 1]
        z = window_depths(depth, rows, cols)
        hole = ~np.isfinite(z)
        z[hole] = plane.depth_at(camera, rows[hole], cols[hole])
        r = np.clip(np.rint(rows).astype(int), 0, height - 1)
        c = np.clip(np.rint(cols).astype(int), 0, width - 1)
        points = camera.back_project(rows, cols, z).reshape(-1, 3)
        parts.append((moved, prior - SLIDE_PENALTY, z, points, labels[r, c]))
    n = len(parts)

    def tiled(values: np.ndarray) -> np.ndarray:
        return np.concatenate([values] * n)

    slid = Grasps(
        np.concatenate([p[0] for p in parts]),
        tiled(cand.angles),
        tiled(cand.openings),
        tiled(cand.jaws),
        tiled(np.asarray(cand.quality)),
    )
    return slid, *(np.concatenate([p[i] for p in parts]) for i in range(1, 5))  # type: ignore[return-value]


def _tail(values: Any, start: int) -> Any:
    """``values`` (a :class:`Grasps` or an array) from position ``start`` on."""
    if isinstance(values, Grasps):
        return Grasps(*(None if v is None else v[start:] for v in vars(values).values()))
    return values[start:]


@dataclass
class _Pool:
    """Candidates (frame pixels) with their ranking prior, depths, camera-frame centres and
    object labels, and once checked (:meth:`check`) which are executable, their ranking
    scores and margins."""

    grasps: Grasps
    prior: np.ndarray
    z: np.ndarray
    centres: np.ndarray
    groups: np.ndarray
    ok: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    score: np.ndarray = field(default_factory=lambda: np.zeros(0))
    clearance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    antipodal: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def check(
        self,
        depth: np.ndarray,
        camera: PinholeCamera,
        plane: Plane,
        jaws: JawCheck | None,
        checks: Checks | None,
        weight: float,
    ) -> dict[str, int]:
        """Run the jaw check (openings replaced by the checked ones) and the executability
        checks; the rejections of each rule."""
        n = len(self.grasps)
        counts: dict[str, int] = {}
        alive = np.arange(n)
        if jaws is not None:
            result = check_jaws(self.grasps, depth, camera, plane, jaws)
            self.grasps.openings[result.keep] = result.openings_px
            alive = result.keep
            counts.update(jaws_not_raised=result.not_raised, jaws_blocked=result.blocked)
        self.ok, self.score = np.zeros(n, bool), np.full(n, -np.inf)
        self.clearance, self.antipodal = np.full(n, np.nan), np.full(n, np.nan)
        if checks is None:
            self.ok[alive], self.score[alive] = True, self.prior[alive]
            return counts
        fields = self.grasps.__dataclass_fields__
        survivors = Grasps(*(getattr(self.grasps, f)[alive] for f in fields))
        executable = check_grasps(survivors, depth, camera, plane, checks)
        counts.update({f"exec_{name}": v for name, v in executable.counts().items()})
        self.ok[alive] = executable.ok
        self.score[alive] = ranking_score(self.prior[alive], executable, checks, weight)
        self.clearance[alive], self.antipodal[alive] = (
            executable.clearance_m,
            executable.antipodal_deg,
        )
        return counts

    def select(self, which: np.ndarray) -> Grasps:
        """The candidates ``which`` (a boolean mask)."""
        fields = self.grasps.__dataclass_fields__
        return Grasps(*(getattr(self.grasps, f)[which] for f in fields))

    def rest(self, which: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The depths, centres and object labels of the candidates ``which``."""
        return self.z[which], self.centres[which], self.groups[which]

    def subset(self, which: np.ndarray) -> _Pool:
        """The unchecked candidates ``which`` (a boolean mask)."""
        return _Pool(self.select(which), self.prior[which], *self.rest(which))

    def near(self, other: _Pool, chosen: np.ndarray, radius: float) -> np.ndarray:
        """Which candidates lie within ``radius`` (metres) of a grasp ``chosen`` of ``other``
        on the same object (the suppression would keep only one of the two)."""
        gap = np.linalg.norm(self.centres[:, None] - other.centres[chosen][None], axis=2)
        same = self.groups[:, None] == other.groups[chosen][None]
        return ((gap < radius) & same).any(axis=1)

    def join(self, other: _Pool) -> _Pool:
        """This pool and ``other``'s checked candidates, in that order."""
        fields = self.grasps.__dataclass_fields__
        both = Grasps(
            *(np.concatenate([getattr(self.grasps, f), getattr(other.grasps, f)]) for f in fields)
        )
        names = ("prior", "z", "centres", "groups", "ok", "score", "clearance", "antipodal")
        parts = [np.concatenate([getattr(self, a), getattr(other, a)]) for a in names]
        return _Pool(both, *parts)

    def with_turns(
        self,
        turns_deg: tuple[float, ...],
        depth: np.ndarray,
        camera: PinholeCamera,
        plane: Plane,
        jaws: JawCheck | None,
        checks: Checks | None,
        weight: float,
    ) -> _Pool:
        """This checked pool and its rejected candidates turned by ``turns_deg`` (:func:`_turned`),
        checked, in that order (this pool itself when none is rejected or there is no turn)."""
        if not turns_deg or self.ok.all():
            return self
        again = ~self.ok
        turned = _Pool(
            *_turned(self.select(again), self.prior[again], *self.rest(again), turns_deg)
        )
        turned.check(depth, camera, plane, jaws, checks, weight)
        return self.join(turned)

    def best(self, radius: float) -> np.ndarray:
        """Positions of the executable candidates kept by the suppression, best first."""
        alive = np.flatnonzero(self.ok)
        return alive[suppress(self.centres[alive], self.score[alive], radius, self.groups[alive])]


def _concat(found: list[Grasps]) -> Grasps:
    return Grasps(
        np.concatenate([g.centres for g in found]).reshape(-1, 2),
        np.concatenate([g.angles for g in found]),
        np.concatenate([g.openings for g in found]),
        np.concatenate([g.jaws for g in found]),
        np.concatenate([g.quality for g in found]),
    )


def _in_region(
    found: Grasps,
    region: np.ndarray,
    depth: np.ndarray,
    camera: PinholeCamera,
    plane: Plane,
    labels: np.ndarray,
) -> tuple[Grasps, np.ndarray, np.ndarray, np.ndarray]:
    """The grasps ``found`` (frame pixels) centred in the region, with their depths (the
    centre's robust depth, the plane's in a hole), camera-frame centres and object labels."""
    rows, cols = found.centres[:, 0], found.centres[:, 1]
    r, c = np.rint(rows).astype(int), np.rint(cols).astype(int)
    inside = (r >= 0) & (r < depth.shape[0]) & (c >= 0) & (c < depth.shape[1])
    inside[inside] = region[r[inside], c[inside]]
    keep = np.flatnonzero(inside)
    z = window_depths(depth, rows[keep], cols[keep])
    in_hole = ~np.isfinite(z)  # a centre in a hole: the depth of the plane there
    z[in_hole] = plane.depth_at(camera, rows[keep][in_hole], cols[keep][in_hole])
    centres = camera.back_project(rows[keep], cols[keep], z).reshape(-1, 3)
    fields = found.__dataclass_fields__
    cand = Grasps(*(np.array(getattr(found, f)[keep]) for f in fields))
    return cand, z, centres, labels[r[keep], c[keep]]


def _with_prior(
    found: tuple[Grasps, np.ndarray, np.ndarray, np.ndarray],
) -> tuple[Grasps, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_in_region`'s candidates with their ranking prior (their quality) second."""
    grasps, z, centres, groups = found
    return grasps, np.asarray(grasps.quality, np.float64), z, centres, groups


def predict_metric(
    maps: Callable[[np.ndarray], GraspMaps],
    modality: str,
    input_size: int,
    scale: TrainingScale,
    rgb: np.ndarray | None,
    depth: np.ndarray | None,
    camera: PinholeCamera,
    roi: tuple[int, int, int, int] | None = None,
    workspace_mask: np.ndarray | None = None,
    k: int = 1,
    min_distance: int = MIN_DISTANCE_PX,
    threshold: float | None = THRESHOLD,
    depth_input: str = "depth",
    seed: int = 0,
    tie_tolerance: float = 0.0,
    jaws: JawCheck | None = None,
    holes: str = "fill",
    multiple: int = 1,
    pass_pixels: int = MAX_PASS_PIXELS,
    checks: Checks | None = None,
    separation_m: float | None = SEPARATION_M,
    ranking_weight: float = RANKING_WEIGHT,
    turns_deg: tuple[float, ...] = TURNS_DEG,
    slide_m: float = SLIDE_M,
    plane: Plane | None = None,
    on_tiling: Callable[[Tiling], None] | None = None,
    fill: int = FILL,
    fill_threshold: float = FILL_THRESHOLD,
    rescue: Checks | None = None,
) -> Prediction:
    """The best ``k`` grasps of a frame at the network's ``scale`` (module docstring).

    ``maps``: the network (inputs ``(B, C, S, S)`` -> raw maps) of ``modality`` and input side
    ``input_size``; ``rgb`` ``(H, W, 3)`` uint8 (when the modality uses it); ``depth``
    ``(H, W)`` z-depth metres (always: the plane comes from it; holes are zero or NaN and are
    filled as ``pegg-predict`` fills them); ``camera``: the frame's intrinsics; ``roi``
    ``(x, y, w, h)`` and/or a boolean ``workspace_mask`` ``(H, W)`` limit the grasp centres;
    ``jaws``: the jaw clearance check (module docstring), ``None`` for the network's openings;
    ``holes``: the network's depth hole rule (:mod:`pegg.data.holes`); ``multiple``: the
    network's input sides are multiples of it; ``pass_pixels``: the most input pixels of one
    run of the network (a larger canvas is tiled: :class:`~pegg.inference.metric.tiling.Tiling`);
    ``checks``: the
    executability checks (``None``: none); ``separation_m``: the spacing of grasps (module
    docstring; ``None``: ``min_distance`` input pixels); ``ranking_weight``: the geometry's
    weight in the checked ranking; ``turns_deg``: with the checks, each candidate is also
    tried turned by these angles about its centre, and ``slide_m`` slid either way along its
    jaw direction (0: not; module docstring);
    ``fill``: with the checks, the most candidates per pass taken at the quality map's best
    pixels above ``fill_threshold`` while fewer than ``k`` are found (module docstring; 0:
    none); ``plane``: the working
    plane when it is known (camera frame, e.g. from a robot's camera pose), fitted to the depth
    when ``None``; ``on_tiling``: called with the tiling before the network runs (a simulated
    network that labels each tile from the scene needs it); ``rescue``: without ``checks``,
    a frame none of whose candidates passes the jaw check is searched again on the same maps
    with these checks, their turns, fill and slides (``None``: not; the closed loop's default,
    where the checks are off).
    """
    if separation_m is not None and not (math.isfinite(separation_m) and separation_m > 0):
        raise InputError(f"separation_m={separation_m!r}: expected metres > 0 (or None)")
    if depth is None:
        raise InputError("depth=: metric-scale prediction needs the depth image (the plane)")
    if depth_input not in DEPTH_INPUTS:
        raise InputError(f"depth_input={depth_input!r}: expected one of {', '.join(DEPTH_INPUTS)}")
    if needs_rgb(modality) and rgb is None:
        raise InputError(f"modality {modality!r} needs rgb=; got None")
    check_frame_size(rgb, depth)
    check_frame_pixels(*depth.shape[:2])
    check_intrinsics(camera, depth.shape)
    region, box = check_region(depth.shape, roi, workspace_mask)
    t0 = time.perf_counter()
    valid = valid_depth(depth)
    if not valid.any():
        raise InputError("depth: the depth image has no valid (positive) pixel")
    if plane is None:
        plane = fit_plane(depth, camera, seed=seed)  # the whole frame (skipping holes)
    centre = (box[0] + (box[2] - 1) / 2, box[1] + (box[3] - 1) / 2)
    frame_m_per_px = float(plane.depth_at(camera, *centre)) / camera.fx
    if separation_m is None:
        peak_px, radius = min_distance, min_distance * scale.m_per_px
    else:
        peak_px, radius = max(1, round(separation_m / scale.m_per_px)), separation_m
    stride = max(input_size - 2 * peak_px, input_size // 4)
    factor = frame_m_per_px / scale.m_per_px
    tiling = Tiling.plan(box, factor, input_size, stride, multiple, pass_pixels, pad=peak_px)
    check_canvas(*tiling.canvas, len(tiling.starts), tiling.factor, frame_m_per_px)
    t1 = time.perf_counter()
    d_canvas = (
        _depth_canvas(depth, valid, camera, plane, tiling, depth_input, holes)
        if needs_depth(modality)
        else None
    )
    c_canvas = resample(rgb, tiling) if needs_rgb(modality) and rgb is not None else None
    t2 = time.perf_counter()
    x = tiling.inputs(make_input(d_canvas, c_canvas, modality))  # normalised as one image
    t3 = time.perf_counter()
    if on_tiling is not None:
        on_tiling(tiling)
    raw = run_passes(maps, x, pass_pixels)
    t4 = time.perf_counter()
    candidates = k if jaws is None and checks is None else max(4 * k, k + 8)
    detection = detect_outputs(
        raw,
        k=candidates,
        min_distance=peak_px,
        threshold=threshold,
        tie_tolerance=tie_tolerance,
    )
    per_tile = detection.grasps
    found = _concat([tiling.grasps_to_frame(g.numpy(), i) for i, g in enumerate(per_tile)])
    assert found.quality is not None, "predict_grasps scores every grasp"
    labels = object_labels(depth, camera, plane)
    cand, z, centres, groups = _in_region(found, region, depth, camera, plane, labels)
    quality = np.asarray(cand.quality)
    fields = found.__dataclass_fields__
    counts = {"tile_grasps": len(found), "outside_region": len(found) - len(cand)}
    unchecked = None
    margins: tuple[np.ndarray, np.ndarray] | None = None
    if jaws is None and checks is None:
        chosen = suppress(centres, quality, radius, groups)
        counts["duplicates"] = len(cand) - len(chosen)
    else:
        first = suppress(centres, quality, radius, groups)[:k]
        unchecked = Grasps(*(getattr(cand, f)[first] for f in fields))
        pool = _Pool(cand, quality, z, centres, groups)
        checked = pool.check(depth, camera, plane, jaws, checks, ranking_weight)
        counts.update(checked)  # the rejections of the network's own candidates
        if checks is None and rescue is not None and not pool.ok.any():
            checks = rescue  # nothing executable: the checks' search on the same maps
            pool.check(depth, camera, plane, jaws, checks, ranking_weight)
            counts["rescued"] = 1
        turns = tuple(t for t in turns_deg if t != 0)
        if checks is not None:
            pool = pool.with_turns(turns, depth, camera, plane, jaws, checks, ranking_weight)
        chosen = pool.best(radius)
        if checks is not None and fill > 0 and len(chosen) < k:
            q, a, o = (m.detach().cpu().numpy() for m in detection[:3])
            spacing = max(1, round(FILL_SPACING * peak_px))
            spread = spread_grasps(q, a, o, k=fill, spacing=spacing, threshold=fill_threshold)
            more = _concat([tiling.grasps_to_frame(g, i) for i, g in enumerate(spread)])
            extra = _Pool(*_with_prior(_in_region(more, region, depth, camera, plane, labels)))
            extra = extra.subset(~extra.near(pool, chosen, radius))
            extra.check(depth, camera, plane, jaws, checks, ranking_weight)
            extra = extra.with_turns(turns, depth, camera, plane, jaws, checks, ranking_weight)
            pool = pool.join(extra)
            chosen = pool.best(radius)
        if checks is not None and slide_m > 0 and len(chosen) < k:
            every = np.ones(len(pool.grasps), bool)  # at the network's angle and turned
            slid = _slid(
                pool.select(every), pool.prior, depth, camera, plane, labels, slide_m,
                pool.rest(every),
            )  # fmt: skip
            extra = _Pool(*(_tail(part, len(pool.grasps)) for part in slid))
            extra.check(depth, camera, plane, jaws, checks, ranking_weight)
            pool = pool.join(extra)
            chosen = pool.best(radius)
        cand, z, centres = pool.grasps, pool.z, pool.centres
        if checks is not None:
            margins = pool.clearance[chosen][:k], pool.antipodal[chosen][:k]
        counts["duplicates"] = int(pool.ok.sum()) - len(chosen)
    index = chosen[:k]  # positions in cand
    grasps = Grasps(*(getattr(cand, f)[index] for f in fields))
    t5 = time.perf_counter()
    z = z[index]
    return Prediction(
        grasps,
        dict(zip(METRIC_STAGES, np.diff([t0, t1, t2, t3, t4, t5]).tolist(), strict=True)),
        counts,
        metric=MetricFields(
            centres[index],
            z,
            grasps.openings * z / camera.fx,
            grasps.jaws * z / camera.fx,
            plane,
            tiling,
            frame_m_per_px,
            scale,
            pass_quality=detection.quality.detach().cpu().numpy(),
            unchecked=unchecked,
            clearance_m=None if margins is None else margins[0],
            antipodal_deg=None if margins is None else margins[1],
            peak_distance_px=peak_px,
        ),
    )
