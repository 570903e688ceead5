"""Generate whole synthetic datasets: scenes, sensor depth, grasp labels and files on disk.

Scene ``i`` of a dataset with seed ``s`` draws everything from one generator seeded with
``(s, i, attempt)``, so scenes are independent of each other, of how many are generated and of
how many processes generate them; a scene in which no grasp is found is rendered again with the
next ``attempt``.
"""

from __future__ import annotations

import inspect
import json
import math
import multiprocessing
import time
from dataclasses import asdict, dataclass, is_dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from pegg import atomic
from pegg.data.synthetic.options import MAX_OBJECTS, PRESET_NAMES, check_objects
from pegg.data.synthetic.writers import (
    CAMERA_FILE,
    FORMATS,
    CornellWriter,
    camera_record,
    layout_files,
    make_writer,
    read_manifest,
    remove_generated,
    write_manifest,
)
from pegg.gripper import CORNELL_LAYOUT_GRIPPER, Gripper
from pegg.labeller import GraspLabels, Sampling, sample_grasps
from pegg.world import (
    BACKGROUNDS,
    OBJECT_SETS,
    TABLE_STYLES,
    RenderCamera,
    RenderedScene,
    SceneStyle,
    TabletopWorld,
    sense,
    stereo_depth,
)

MAX_ATTEMPTS = 20


def format_camera(fmt: str, size: int) -> RenderCamera:
    """The camera of a dataset format: Jacquard ``size x size`` (40 deg, 0.5 m high),
    Cornell always 640x480 (45 deg vertical field of view, about a Kinect, 0.5 m high)."""
    if fmt == "jacquard":
        return RenderCamera.from_fov(size, size, fov_y_deg=40.0, height_m=0.5)
    if fmt == "cornell":
        return RenderCamera.from_fov(640, 480, fov_y_deg=45.0, height_m=0.5)
    raise ValueError(f"format must be one of {FORMATS}; got {fmt!r}")


@dataclass(frozen=True)
class Views:
    """Camera poses drawn for each scene, like those of an eye-in-hand camera approaching a
    grasp: the height above the table uniform in ``heights_m`` (metres; ``None`` keeps the
    format's camera height) and the optical axis tilted from the vertical by an angle uniform in
    ``0..max_tilt_deg`` (degrees) towards a uniform azimuth, looking at the table's centre."""

    heights_m: tuple[float, float] | None = None
    max_tilt_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.heights_m is not None:
            lo, hi = self.heights_m
            if not 0.1 <= lo <= hi <= 2.0:
                raise ValueError(
                    f"camera heights must be a range MIN-MAX metres with 0.1 <= MIN <= MAX <= 2; "
                    f"got {self.heights_m}"
                )
        if not 0.0 <= self.max_tilt_deg <= 30.0:
            raise ValueError(f"camera tilt must be within 0..30 degrees; got {self.max_tilt_deg}")

    def draw(
        self, rng: np.random.Generator, camera: RenderCamera
    ) -> tuple[RenderCamera, tuple[float, float] | None]:
        """The scene's camera and its tilt ``(tilt_rad, azimuth_rad)`` (``None``: top-down),
        drawn from ``rng`` in this order: height, tilt, azimuth."""
        if self.heights_m is not None:
            camera = camera.at_height(float(rng.uniform(*self.heights_m)))
        if self.max_tilt_deg <= 0.0:
            return camera, None
        tilt = math.radians(float(rng.uniform(0.0, self.max_tilt_deg)))
        return camera, (tilt, float(rng.uniform(0.0, 2 * math.pi)))

    def to_json(self) -> dict:
        return asdict(self)


_CORNELL = {
    "fmt": "cornell",
    "objects": (1, 1),
    "background": "light",
    "object_set": "everyday",
    "sampling": Sampling(max_positives=5, max_negatives=3),
    "gripper": CORNELL_LAYOUT_GRIPPER,
}
TRAINING_SENSORS = ("stereo", "structured_light", "industrial")
TRAINING_TABLES = ("plain", "textured", "cluttered", "saturated", "dark", "wood", "foam")
_REALISTIC_STYLE = SceneStyle(
    sensors=TRAINING_SENSORS,
    fov_y_deg=(35.0, 55.0),
    tables=TRAINING_TABLES,
    bin_probability=0.3,
    shiny_probability=0.25,
    colour_jitter=0.6,
)
_REALISTIC = {
    "fmt": "jacquard",
    "size": 320,
    "objects": (1, 5),
    "background": "cluttered",
    "object_set": "realistic",
    "views": Views(heights_m=(0.35, 0.8), max_tilt_deg=15.0),
    "style": _REALISTIC_STYLE,
}


def _held_out(**changes: Any) -> dict:
    """The ``realistic`` preset with ``views`` / ``style`` fields or other settings replaced."""
    preset: dict[str, Any] = dict(_REALISTIC)
    for key in ("views", "style"):
        fields = {k: changes.pop(k) for k in list(changes) if hasattr(preset[key], k)}
        preset[key] = replace(preset[key], **fields)
    return {**preset, **changes}


PRESETS: dict[str, dict] = dict(
    zip(
        PRESET_NAMES,
        (
            _CORNELL,
            {
                **_CORNELL,
                "views": Views(heights_m=(0.6, 0.7)),
                "style": SceneStyle(sensors=("structured_light",), fov_y_deg=(45.0, 45.0)),
            },
            _REALISTIC,
            _held_out(sensors=("active_stereo",)),
            _held_out(heights_m=(0.85, 1.0)),
            _held_out(tables=("metal", "light")),
            _held_out(object_set="random"),
        ),
        strict=True,
    )
)
"""Named settings of :func:`generate_dataset` (``pegg-synth --preset NAME``; the names, in
order: :data:`pegg.data.synthetic.options.PRESET_NAMES`).

- ``cornell``: one everyday object on a plain pale table seen from Cornell's camera (the Cornell
  layout's 0.5 m, 640x480), labelled like Cornell's human rectangles: at most 5 positives and 3
  negatives per image, openings 1 cm wider than the object on each side (about 12 px) instead of
  5 mm.
- ``cornell_sl``: ``cornell`` through the ``structured_light`` (Kinect v1-like) sensor from
  0.6-0.7 m (45 degree vertical, 58 degree horizontal field of view at 640x480).
- ``realistic``: the training ranges of realistic scenes: 320 px Jacquard layout, 1-5 objects
  (everyday, tools, household), cameras 0.35-0.8 m above the table with 35-55 degree vertical
  field of view tilted up to 15 degrees, the :data:`TRAINING_SENSORS` and
  :data:`TRAINING_TABLES`, bins in 30 % of scenes, 25 % shiny objects, colour jitter 0.6.
- held-out sets outside those ranges, ``realistic`` otherwise: ``transfer_sensor`` (the
  ``active_stereo`` sensor), ``transfer_distance`` (cameras 0.85-1.0 m above the table:
  smaller objects in the image), ``transfer_table`` (``metal`` and ``light`` tables),
  ``transfer_objects`` (pybullet's ``random`` shapes).
"""


@dataclass
class GenerationReport:
    """What :func:`generate_dataset` did: scenes written, scenes re-rendered because no grasp was
    found, positive and negative grasps written, and wall-clock seconds."""

    fmt: str
    out: Path
    scenes_written: int
    scenes_regenerated: int
    grasps_written: int
    negatives_written: int
    seconds: float

    def summary(self) -> str:
        rate = self.scenes_written / self.seconds if self.seconds > 0 else float("inf")
        return (
            f"{self.fmt}: {self.scenes_written} scenes, {self.grasps_written} grasps "
            f"({self.negatives_written} negatives), {self.scenes_regenerated} scenes regenerated "
            f"for lack of grasps, {self.seconds:.1f} s ({rate:.2f} scenes/s) -> {self.out}"
        )


@dataclass
class LabelledScene:
    """A rendered scene, its sensor depth (metres, holes 0; the stereo-like model unless a
    style chose another, named ``sensor``), its grasp labels, the renders it took, and the camera
    that saw it with its tilt ``(tilt_rad, azimuth_rad)`` (``None``: top-down; :class:`Views`)."""

    scene: RenderedScene
    stereo: np.ndarray
    labels: GraspLabels
    attempts: int
    camera: RenderCamera
    tilt: tuple[float, float] | None = None
    sensor: str = "stereo"

    def record(self) -> dict:
        """What the scene's sensor and scale were: the sensor model, ``fx`` (pixels), the
        camera's height (metres), metres per pixel at the table (height / fx), the vertical
        field of view and the tilt (degrees)."""
        fx, height = self.camera.pinhole.fx, self.camera.height_m
        assert height is not None, "a scene's camera is posed top-down (height_m)"
        return {
            "sensor": self.sensor,
            "fx": fx,
            "camera_height_m": height,
            "metres_per_pixel": height / fx,
            "fov_y_deg": self.camera.fov_y_deg,
            "tilt_deg": 0.0 if self.tilt is None else math.degrees(self.tilt[0]),
        }


def scene_rng(seed: int, index: int, attempt: int) -> np.random.Generator:
    """The generator of scene ``index`` (its ``attempt``-th try) in a dataset with ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([seed, index, attempt]))


def check_generator_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}; got {value!r}")


def make_scene(
    world: TabletopWorld,
    camera: RenderCamera,
    seed: int,
    index: int,
    objects: tuple[int, int] = (1, 3),
    background: str = "cluttered",
    object_set: str = "mixed",
    gripper: Gripper | None = None,
    views: Views | None = None,
    sampling: Sampling | None = None,
    style: SceneStyle | None = None,
) -> LabelledScene:
    """Render and label scene ``index``; re-render (next attempt) until a grasp is found.

    ``cluttered`` scenes take the larger of two draws of the object count. ``views`` draws the
    scene's camera pose (after the object count); ``None`` keeps ``camera`` top-down.
    ``sampling`` sets how many grasps are labelled (``pegg.labeller.Sampling``). ``style``
    (:class:`pegg.world.SceneStyle`) draws, after the pose, the field of view, then the scene's
    table, bin, shininess and colour jitter (:meth:`TabletopWorld.render_scene`), then its
    sensor model; ``None`` renders the stereo-like depth.
    """
    lo, hi = objects
    for attempt in range(MAX_ATTEMPTS):
        rng = scene_rng(seed, index, attempt)
        count = int(rng.integers(lo, hi + 1))
        if background == "cluttered":
            count = max(count, int(rng.integers(lo, hi + 1)))
        view, tilt = (camera, None) if views is None else views.draw(rng, camera)
        sensor = "stereo"
        if style is None:
            scene = world.render_scene(rng, view, count, object_set, background, tilt)
            stereo = stereo_depth(scene.depth, view.pinhole.fx, rng)
        else:
            view = style.draw_camera(rng, view)
            scene = world.render_scene(rng, view, count, object_set, background, tilt, style)
            sensor = style.draw_sensor(rng)
            stereo = sense(sensor, scene.depth, view.pinhole.fx, rng, scene.rgb, scene.shiny)
        fx = view.pinhole.fx
        # a tilted table is no longer at one depth: its nearest point bounds the free-table test
        if tilt is None:
            assert view.height_m is not None, "an untilted camera is posed top-down (height_m)"
            table_depth = view.height_m
        else:
            table_depth = float(scene.depth[scene.labels == 0].min())
        labels = sample_grasps(scene.depth, scene.labels, table_depth, fx, rng, gripper, sampling)
        if len(labels.positives) > 0:
            return LabelledScene(scene, stereo, labels, attempt + 1, view, tilt, sensor)
    raise RuntimeError(
        f"scene {index} (seed {seed}): no grasp found in {MAX_ATTEMPTS} renders; "
        "check the gripper range against the object sizes"
    )


@dataclass(frozen=True)
class _Job:
    """What every scene of one :func:`generate_dataset` call shares (sent to each process)."""

    fmt: str
    root: Path
    camera: RenderCamera
    seed: int
    objects: tuple[int, int]
    background: str
    object_set: str
    gripper: Gripper
    views: Views | None
    sampling: Sampling | None
    style: SceneStyle | None = None


_worker_state: dict = {}


def _write_scene(world: TabletopWorld, job: _Job, index: int) -> tuple[int, int, int, dict]:
    """Render, label and write scene ``index``: its attempts, positives, negatives and
    :meth:`LabelledScene.record` (with its ``index``)."""
    sample = make_scene(
        world,
        job.camera,
        job.seed,
        index,
        job.objects,
        job.background,
        job.object_set,
        job.gripper,
        job.views,
        job.sampling,
        job.style,
    )
    make_writer(job.fmt, job.root, job.camera).write(
        index, sample.scene, sample.stereo, sample.labels
    )
    counts = sample.attempts, len(sample.labels.positives), len(sample.labels.negatives)
    return *counts, {"index": index, **sample.record()}


def _start_worker(job: _Job) -> None:
    _worker_state["world"] = TabletopWorld()
    _worker_state["job"] = job


def _worker_scene(index: int) -> tuple[int, int, int, dict]:
    return _write_scene(_worker_state["world"], _worker_state["job"], index)


def _run_jobs(job: _Job, scenes: int, workers: int):
    """Each scene's counts, in this process (``workers == 1``) or in ``workers`` fresh
    (spawned) processes, each with its own world."""
    if workers == 1:
        with TabletopWorld() as world:
            for index in range(scenes):
                yield _write_scene(world, job, index)
        return
    context = multiprocessing.get_context("spawn")
    with context.Pool(workers, initializer=_start_worker, initargs=(job,)) as pool:
        yield from pool.imap_unordered(_worker_scene, range(scenes), chunksize=4)


def dataset_exists(fmt: str, out: str | Path) -> bool:
    """Whether ``out`` holds a ``fmt`` dataset: a complete one from this generator, or (without a
    generator manifest) any grasp file of the real layout."""
    check_generator_choice("format", fmt, FORMATS)
    root = Path(out)
    if not root.is_dir():
        return False
    manifest = read_manifest(root)
    if manifest is not None and manifest.get("format") == fmt:
        return bool(manifest.get("complete"))
    return bool(layout_files(root, fmt))


#: The parameters of :func:`generate_dataset` that do not change the files it writes; every other
#: one is recorded in the manifest (:func:`generation_arguments`).
UNRECORDED = ("out", "overwrite", "progress", "workers")


def generation_arguments(**arguments: Any) -> dict:
    """The manifest's record of a :func:`generate_dataset` call with ``arguments``: every
    parameter but :data:`UNRECORDED`, defaults filled in, as JSON values (``fmt`` as ``format``,
    dataclasses as dicts, ``size`` as the images' ``[width, height]``). Two calls write the same
    files exactly when their records are equal, so a dataset's manifest tells whether it is the
    one a configuration asks for."""
    bound = inspect.signature(generate_dataset).bind_partial(**arguments)
    bound.apply_defaults()
    record: dict[str, Any] = {
        "format" if name == "fmt" else name: asdict(value)
        if is_dataclass(value) and not isinstance(value, type)
        else value
        for name, value in bound.arguments.items()
        if name not in UNRECORDED
    }
    camera = format_camera(record["format"], record["size"])
    record["size"] = [camera.pinhole.width, camera.pinhole.height]
    return json.loads(json.dumps(record))


def _prepare_output(root: Path, overwrite: bool) -> None:
    """Refuse a folder holding a dataset unless ``overwrite``; then delete only our own files."""
    if root.exists() and not root.is_dir():
        raise NotADirectoryError(f"output {root} exists and is not a folder")
    if not root.exists():
        return
    manifest = read_manifest(root)
    ours = set(manifest.get("files", [])) if manifest else set()
    foreign = [f for fmt in FORMATS for f in layout_files(root, fmt) if f not in ours]
    if foreign:
        raise FileExistsError(
            f"output {root} holds a dataset not written by pegg-synth (e.g. {foreign[0]}); "
            "refusing to write into it, even with --overwrite: choose another folder"
        )
    if manifest is None:
        return
    if not overwrite:
        state = "a complete" if manifest.get("complete") else "an incomplete"
        raise FileExistsError(
            f"output {root} already holds {state} pegg-synth {manifest.get('format')} dataset "
            f"({manifest.get('scenes')} scenes); pass --overwrite (overwrite=True) to replace it"
        )
    remove_generated(root, manifest)


def generate_dataset(
    fmt: str,
    out: str | Path,
    scenes: int,
    seed: int = 0,
    size: int = 1024,
    objects: tuple[int, int] = (1, 3),
    background: str = "cluttered",
    object_set: str = "mixed",
    overwrite: bool = False,
    progress: bool = True,
    views: Views | None = None,
    sampling: Sampling | None = None,
    gripper: Gripper | None = None,
    workers: int = 1,
    style: SceneStyle | None = None,
) -> GenerationReport:
    """Write ``scenes`` synthetic scenes in the ``fmt`` layout (``jacquard`` or ``cornell``) under
    ``out``.

    ``size`` is Jacquard's image side in pixels (Cornell is always 640x480); ``objects`` the
    range of objects dropped per scene; ``background`` one of ``plain``, ``textured``,
    ``cluttered``; ``object_set`` one of ``random``, ``everyday``, ``mixed``. The same arguments
    give the same grasp files byte for byte, whatever ``workers`` (the processes rendering
    scenes). ``views`` draws a camera pose per scene (heights, tilts), ``sampling`` and
    ``gripper`` set the labelling (defaults: ``pegg.labeller``'s). A folder already holding a
    dataset is refused unless ``overwrite``, which deletes only the files this generator wrote
    there. The manifest records :func:`generation_arguments` of the call. ``style``
    (:class:`pegg.world.SceneStyle`) makes realistic scenes (sensor models, fields of view,
    table styles, bins, shiny objects, colour jitter; :data:`PRESETS` ``realistic``); its
    datasets' ``camera.json`` also records the style and each scene's sensor and scale.
    """
    arguments = dict(locals())  # first: locals() holds exactly the arguments
    check_generator_choice("format", fmt, FORMATS)
    check_generator_choice("background", background, BACKGROUNDS if style is None else TABLE_STYLES)
    check_generator_choice("object set", object_set, OBJECT_SETS)
    objects = check_objects(objects)
    if scenes < 1:
        raise ValueError(f"scenes must be >= 1; got {scenes}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0; got {seed}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1; got {workers}")
    if fmt == "jacquard" and not 32 <= size <= 4096:
        raise ValueError(f"size must be within 32..4096 pixels; got {size}")
    if fmt == "cornell" and scenes > CornellWriter.max_scenes:
        raise ValueError(
            f"scenes must be <= {CornellWriter.max_scenes} for cornell (pcd0100..pcd9999)"
        )

    recorded = generation_arguments(**arguments)
    root = Path(out)
    _prepare_output(root, overwrite)
    camera = format_camera(fmt, size)
    writer = make_writer(fmt, root, camera)
    files = [f for i in range(scenes) for f in writer.scene_files(i)] + [CAMERA_FILE]
    clashes = [f for f in files if (root / f).exists()]
    if clashes:
        raise FileExistsError(f"output {root}: {clashes[0]} exists and would be overwritten")

    gripper = gripper or Gripper()
    manifest = {
        "generator": "pegg-synth",
        **recorded,
        "complete": False,
        "files": files,
        "derived": [f for i in range(scenes) for f in writer.derived_files(i)],
        "dirs": writer.scene_dirs(scenes),
    }
    root.mkdir(parents=True, exist_ok=True)
    write_manifest(root, manifest)

    start = time.perf_counter()
    regenerated = grasps = negatives = 0
    job = _Job(
        fmt, root, camera, seed, objects, background, object_set, gripper, views, sampling, style
    )
    bar = tqdm(total=scenes, desc=f"pegg-synth {fmt}", unit="scene", disable=not progress)
    records = []
    for attempts, positives, negative_count, record in _run_jobs(job, scenes, workers):
        records.append(record)
        regenerated += attempts - 1
        grasps += positives
        negatives += negative_count
        bar.update()
    bar.close()
    record = camera_record(fmt, camera, gripper)
    if style is not None:
        record["sensor_depth"] = "the stereo depth files hold each scene's sensor model's depth"
        record["style"] = style.to_json()
        record["scenes"] = sorted(records, key=lambda r: r["index"])
    atomic.write_json(root / CAMERA_FILE, record, indent=2)
    manifest["complete"] = True
    write_manifest(root, manifest)
    return GenerationReport(
        fmt, root, scenes, regenerated, grasps, negatives, time.perf_counter() - start
    )


__all__ = [
    "MAX_OBJECTS",
    "PRESETS",
    "TRAINING_SENSORS",
    "TRAINING_TABLES",
    "GenerationReport",
    "LabelledScene",
    "Views",
    "format_camera",
    "dataset_exists",
    "generate_dataset",
    "generation_arguments",
    "make_scene",
    "scene_rng",
]
