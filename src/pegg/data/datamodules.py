"""LightningDataModules for Cornell, Jacquard and the generated synthetic datasets.

Following the lineage of the published results, the held-out part of the split (10 % by default)
is both the validation and the test set. Training batches come from :class:`EpochSampler`
(reshuffled and re-augmented every epoch, reproducibly from ``seed``); ``batches_per_epoch``
fixes the epoch length (the lineage's 1000 batches) by drawing from successive permutations.
Arguments are checked at construction, before any work, with messages saying what to change.
"""

from __future__ import annotations

import importlib
import inspect
import json
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import cv2
import lightning as L
import torch
from torch.utils.data import DataLoader

from pegg.data.augment import ZOOM_RANGE, Augmentation, check_zoom_range
from pegg.data.cornell import (
    CornellDataset,
    find_cornell_samples,
    first_cornell_image,
    prepare_cornell_depth,
)
from pegg.data.dataset import EpochSampler, GraspDataset, check_fits, collate_grasps, png_size
from pegg.data.holes import check_hole_rule
from pegg.data.jacquard import (
    JacquardDataset,
    check_depth_kind,
    first_jacquard_sample,
    image_side,
)
from pegg.data.manifest import (
    CAMERA_FILE,
    IncompleteDatasetError,
    check_complete,
    read_manifest,
)
from pegg.data.normalise import channels_for, check_modality, needs_depth, needs_rgb
from pegg.data.prepared import (
    PREPARED_MANIFEST,
    PreparedDataset,
    PreparedMismatchError,
    PreparedSettings,
    check_prepared,
    check_prepared_mode,
    describe_differences,
    prepare_dataset,
    prepared_location,
)
from pegg.data.splits import SPLITS, split_indices
from pegg.errors import ConfigError, DataError
from pegg.scale import TrainingScale, cornell_scale, jacquard_scale, synthetic_scale

__all__ = ["CornellDataModule", "GraspDataModule", "JacquardDataModule", "SyntheticDataModule"]

SYNTHETIC_FORMATS = ("jacquard", "cornell")

log = logging.getLogger(__name__)


def _positive_int(name: str, value: Any, allow_none: bool = False) -> Any:
    if allow_none and value is None:
        return None
    if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
        raise ValueError(f"{name} must be a positive integer; got {value!r}")
    return value


def _init_worker(worker_id: int) -> None:
    cv2.setNumThreads(1)  # one OpenCV thread per loader worker: workers already run in parallel


class GraspDataModule(L.LightningDataModule):
    """Shared logic: checks, the held-out split as validation and test, dataloaders, and the
    choice between the raw files and a prepared dataset (:mod:`pegg.data.prepared`):
    ``prepared=true`` reads the prepared folder, built by :meth:`prepare_data` when it is missing
    or does not match (the difference is logged), and refuses in :meth:`setup` one that does
    not match; ``auto`` reads it when one matches and the raw files otherwise (saying why when a
    folder exists); ``false`` reads the raw files. ``prepared_dir`` holds the prepared folders
    (default: see :func:`~pegg.data.prepared.prepared_location`); ``prepared_verify`` also
    compares each source file's content hash, not only its size and modification time."""

    #: Jacquard's ``limit`` and Cornell's ``depth_cache`` (set by those modules).
    limit: int | None = None
    depth_cache: str | Path | None = None

    def __init__(
        self,
        root: str | Path,
        input_size: int,
        modality: str,
        train_fraction: float,
        batch_size: int,
        num_workers: int,
        seed: int,
        augment: bool,
        batches_per_epoch: int | None,
        prepared: bool | str = "auto",
        prepared_dir: str | Path | None = None,
        prepared_verify: bool = False,
        zoom: Sequence[float] | None = ZOOM_RANGE,
    ) -> None:
        super().__init__()
        self.root = Path(root).expanduser()
        self.input_size = _positive_int("input_size", input_size)
        self.modality = check_modality(modality)
        if not 0.0 < float(train_fraction) < 1.0:
            raise ValueError(f"train_fraction must be in (0, 1); got {train_fraction!r}")
        self.train_fraction = float(train_fraction)
        self.batch_size = _positive_int("batch_size", batch_size)
        if not isinstance(num_workers, int) or num_workers < 0:
            raise ValueError(f"num_workers must be a non-negative integer; got {num_workers!r}")
        self.num_workers = num_workers
        self.seed = int(seed)
        self.augment = bool(augment)
        self.batches_per_epoch = _positive_int("batches_per_epoch", batches_per_epoch, True)
        self.prepared = check_prepared_mode(prepared)
        self.prepared_dir = prepared_dir
        self.prepared_verify = bool(prepared_verify)
        self.zoom = check_zoom_range(zoom)
        self.train_dataset: GraspDataset | None = None
        self.val_dataset: GraspDataset | None = None
        self.test_dataset: GraspDataset | None = None
        self.num_samples: int | None = None

    @property
    def in_channels(self) -> int:
        """Network input channels of the modality (d 1, rgb 3, rgbd 4)."""
        return channels_for(self.modality)

    def _full_dataset(self) -> GraspDataset:
        raise NotImplementedError

    def _prepared_settings(self) -> PreparedSettings:
        raise NotImplementedError

    @property
    def prepared_location(self) -> Path:
        """The folder of this dataset's prepared form (whether or not it exists)."""
        return prepared_location(self.root, self._prepared_settings(), self.prepared_dir)

    def prepared_differences(self) -> list[str]:
        """What differs between the prepared folder and the raw dataset (empty: it matches)."""
        settings = self._prepared_settings()
        return check_prepared(
            self.prepared_location, settings, self.root, self.limit, self.prepared_verify
        )

    def build_prepared(self, progress: bool = True) -> Path:
        """Prepare the dataset (in ``num_workers`` processes) unless a matching prepared folder
        exists; returns its location."""
        location = self.prepared_location
        differences = self.prepared_differences()
        if not differences:
            log.info("prepared dataset %s matches %s", location, self.root)
            return location
        if (location / PREPARED_MANIFEST).exists():
            log.warning("rebuilding %s: %s", location, describe_differences(differences))
        return prepare_dataset(
            self._prepared_settings(),
            self.root,
            location,
            self.limit,
            self.depth_cache,
            workers=max(1, self.num_workers),
            progress=progress,
        )

    def prepare_data(self) -> None:
        """With ``prepared=true``, build the prepared dataset unless a matching one exists."""
        if self.prepared is True:
            self.build_prepared()

    def _dataset(self) -> GraspDataset:
        """The whole dataset, prepared or raw as ``prepared`` says (see the class docstring)."""
        if self.prepared is False:
            return self._full_dataset()
        location = self.prepared_location
        differences = self.prepared_differences()
        if not differences:
            return PreparedDataset(location, seed=self.seed, limit=self.limit)
        if self.prepared is True:
            raise PreparedMismatchError(
                f"prepared dataset {location} does not match {self.root}: "
                f"{describe_differences(differences)}; prepare it again (pegg-prepare with the "
                "same data settings, or prepare_data()) or set prepared=false"
            )
        if (location / PREPARED_MANIFEST).exists():
            log.warning(
                "reading the raw files of %s, not %s: %s",
                self.root,
                location,
                describe_differences(differences),
            )
        return self._full_dataset()

    def _split(self, n: int) -> tuple[list[int], list[int], list[int]]:
        """``(train, val, test)`` positions of ``n`` samples."""
        train, held = split_indices(n, "object", self.train_fraction, 0, self.seed)
        return train, held, held

    def setup(self, stage: str | None = None) -> None:
        if self.train_dataset is not None:
            return
        full = self._dataset()
        self.num_samples = len(full)
        train, val, test = self._split(len(full))
        augmentation = Augmentation(zoom_range=self.zoom)
        self.train_dataset = full.subset(train, augment=self.augment, augmentation=augmentation)
        self.test_dataset = full.subset(test, augment=False)
        self.val_dataset = self.test_dataset if val == test else full.subset(val, augment=False)

    def _loader(self, dataset: GraspDataset | None, sampler: EpochSampler | None) -> DataLoader:
        if dataset is None:
            raise RuntimeError(f"{type(self).__name__}.setup() must run before its dataloaders")
        return DataLoader(
            dataset,
            batch_size=self.batch_size,
            sampler=sampler,
            shuffle=False,
            num_workers=self.num_workers,
            collate_fn=collate_grasps,
            persistent_workers=self.num_workers > 0,
            worker_init_fn=_init_worker if self.num_workers > 0 else None,
            # fresh worker processes: a worker forked from a parent whose OpenCV thread pool is
            # running can deadlock inside OpenCV (seen in the test loader after training)
            multiprocessing_context="spawn" if self.num_workers > 0 else None,
            pin_memory=torch.cuda.is_available(),
        )

    def train_dataloader(self) -> DataLoader:
        dataset = self.train_dataset
        draws = self.batches_per_epoch and self.batches_per_epoch * self.batch_size
        sampler = EpochSampler(len(dataset), self.seed, draws) if dataset is not None else None
        return self._loader(dataset, sampler)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.val_dataset, None)

    def test_dataloader(self) -> DataLoader:
        return self._loader(self.test_dataset, None)

    def _split_text(self) -> str:
        return "held-out split"

    def describe(self) -> str:
        """One line: data, split sizes (after :meth:`setup`) and input."""
        head = (
            f"{type(self).__name__}({self.root}, {self._split_text()}, input {self.input_size} px "
            f"{self.modality} ({self.in_channels} channels), batch {self.batch_size})"
        )
        if self.train_dataset is None or self.val_dataset is None or self.test_dataset is None:
            return f"{head}: not set up yet"
        if isinstance(self.train_dataset, PreparedDataset):
            head += f" read from {self.train_dataset.location}"
        assert self.val_dataset is not None and self.test_dataset is not None, "set up together"
        return (
            f"{head}: {self.num_samples} samples, train {len(self.train_dataset)}, "
            f"val {len(self.val_dataset)}, test {len(self.test_dataset)}"
        )


class CornellDataModule(GraspDataModule):
    """The Cornell dataset (``ROOT/01 .. ROOT/10``) with an object- or image-wise split.

    Args:
        root: dataset folder.
        input_size: crop side in pixels (at most 480).
        modality: ``d``, ``rgb`` or ``rgbd``.
        split: ``object`` (contiguous blocks of the sorted samples; the paper's table) or
            ``image`` (shuffled with ``seed``).
        train_fraction: training share of the samples (the rest is held out).
        fold: cross-validation fold; rotates the start of the ordered list by whole held-out
            blocks (see :mod:`pegg.data.splits`).
        batch_size, num_workers: dataloader settings.
        seed: seed of the image-wise shuffle, the epoch order and the augmentation.
        augment: rotate and zoom training samples.
        zoom: the zoom's crop fractions ``[min, max]`` (default the published ``[0.5, 1.0]``;
            above 1 zooms out: scale augmentation) or ``None`` (rotation only).
        depth_cache: base folder for derived depth images (default beside the point clouds, or
            ``~/.cache/pegg/cornell`` when the dataset folder is read-only).
        val_as_test: validate on the held-out split (the lineage); if false, the validation set
            is cut from the training part by the same rule.
        holes: the depth hole rule (:mod:`pegg.data.holes`); Cornell's point clouds are always
            inpainted, so only ``fill``.
        batches_per_epoch: training batches per epoch (``None``: one pass over the training set).
        prepared, prepared_dir, prepared_verify: read a prepared dataset (``true``, ``false``
            or ``auto``; see :class:`GraspDataModule`), where the prepared folders are and
            whether matching it hashes every source file.
    """

    def __init__(
        self,
        root: str | Path,
        input_size: int = 224,
        modality: str = "rgbd",
        split: str = "object",
        train_fraction: float = 0.9,
        fold: int = 0,
        batch_size: int = 8,
        num_workers: int = 0,
        seed: int = 0,
        augment: bool = True,
        depth_cache: str | Path | None = None,
        val_as_test: bool = True,
        batches_per_epoch: int | None = None,
        prepared: bool | str = "auto",
        prepared_dir: str | Path | None = None,
        prepared_verify: bool = False,
        zoom: Sequence[float] | None = ZOOM_RANGE,
        holes: str = "fill",
    ) -> None:
        super().__init__(
            root,
            input_size,
            modality,
            train_fraction,
            batch_size,
            num_workers,
            seed,
            augment,
            batches_per_epoch,
            prepared,
            prepared_dir,
            prepared_verify,
            zoom,
        )
        if holes != "fill":
            raise ConfigError(
                f"data.holes={holes!r}: Cornell's depth is inpainted from its point clouds "
                "(holes: fill only)"
            )
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; expected one of: {', '.join(SPLITS)}")
        if not isinstance(fold, int) or isinstance(fold, bool) or fold < 0:
            raise ValueError(f"fold must be a non-negative integer; got {fold!r}")
        self.split, self.fold = split, fold
        self.depth_cache = depth_cache
        self.val_as_test = bool(val_as_test)
        image = first_cornell_image(self.root)
        side = min(png_size(image))
        check_fits(self.input_size, side, f"the image {image} (smaller side {side} px)")
        self.save_hyperparameters()

    def prepare_data(self) -> None:
        """Build the prepared dataset (``prepared=true``; it derives the depth images it needs),
        or derive the depth images from the point clouds (once, in ``num_workers`` processes;
        shows a progress bar)."""
        if self.prepared is True:
            self.build_prepared()
        elif needs_depth(self.modality):
            samples = find_cornell_samples(self.root)
            prepare_cornell_depth(
                samples, self.root, self.depth_cache, workers=max(1, self.num_workers)
            )

    def _full_dataset(self) -> GraspDataset:
        return CornellDataset(
            self.root, self.input_size, self.modality, False, self.seed, self.depth_cache
        )

    def _prepared_settings(self) -> PreparedSettings:
        return PreparedSettings("cornell", self.input_size, self.modality)

    def _split(self, n: int) -> tuple[list[int], list[int], list[int]]:
        train, held = split_indices(n, self.split, self.train_fraction, self.fold, self.seed)
        if self.val_as_test:
            return train, held, held
        fit, val = split_indices(len(train), self.split, self.train_fraction, 0, self.seed)
        return [train[i] for i in fit], [train[i] for i in val], held

    def training_scale(self) -> TrainingScale:
        """Cornell's nominal metres per input pixel (:func:`pegg.scale.cornell_scale`)."""
        return cornell_scale()

    def _split_text(self) -> str:
        return f"{self.split}-wise split fold {self.fold}"


class JacquardDataModule(GraspDataModule):
    """The Jacquard dataset: files sorted, the last ``1 - train_fraction`` held out.

    Args:
        root: dataset folder (``ROOT/<part>/<object>/``).
        input_size: side the whole image is resized to, pixels.
        modality: ``d``, ``rgb`` or ``rgbd``.
        depth: ``perfect`` or ``stereo`` depth images.
        train_fraction: training share of the sorted samples.
        batch_size, num_workers: dataloader settings.
        seed: seed of the epoch order and the augmentation.
        augment: rotate and zoom training samples.
        zoom: the zoom's crop fractions ``[min, max]`` (default the published ``[0.5, 1.0]``;
            above 1 zooms out: scale augmentation) or ``None`` (rotation only).
        limit: use only the first ``limit`` sorted samples (quick runs).
        holes: the depth hole rule, ``fill`` or ``keep`` (:mod:`pegg.data.holes`).
        batches_per_epoch: training batches per epoch (``None``: one pass over the training set).
        prepared, prepared_dir, prepared_verify: read a prepared dataset (``true``, ``false``
            or ``auto``; see :class:`GraspDataModule`), where the prepared folders are and
            whether matching it hashes every source file; a prepared folder of
            all samples serves any ``limit``.
    """

    def __init__(
        self,
        root: str | Path,
        input_size: int = 224,
        modality: str = "rgbd",
        depth: str = "perfect",
        train_fraction: float = 0.9,
        batch_size: int = 8,
        num_workers: int = 0,
        seed: int = 0,
        augment: bool = True,
        limit: int | None = None,
        batches_per_epoch: int | None = None,
        prepared: bool | str = "auto",
        prepared_dir: str | Path | None = None,
        prepared_verify: bool = False,
        zoom: Sequence[float] | None = ZOOM_RANGE,
        holes: str = "fill",
    ) -> None:
        super().__init__(
            root,
            input_size,
            modality,
            train_fraction,
            batch_size,
            num_workers,
            seed,
            augment,
            batches_per_epoch,
            prepared,
            prepared_dir,
            prepared_verify,
            zoom,
        )
        self.depth = check_depth_kind(depth)
        try:
            self.holes = check_hole_rule(holes)
        except ValueError as error:
            raise ConfigError(f"data.holes: {error}") from None
        self.limit = _positive_int("limit", limit, allow_none=True)
        first = first_jacquard_sample(self.root, self.depth)
        use_rgb = needs_rgb(self.modality)
        side = image_side(first, rgb=use_rgb)
        image = first.rgb_path if use_rgb else first.depth_path
        check_fits(self.input_size, side, f"the image {image} (smaller side {side} px)")
        self.save_hyperparameters()

    def _full_dataset(self) -> GraspDataset:
        return JacquardDataset(
            self.root,
            self.input_size,
            self.modality,
            self.depth,
            False,
            self.seed,
            self.limit,
            self.holes,
        )

    def _prepared_settings(self) -> PreparedSettings:
        return PreparedSettings("jacquard", self.input_size, self.modality, self.depth, self.holes)

    def training_scale(self) -> TrainingScale:
        """Jacquard's nominal metres per input pixel (:func:`pegg.scale.jacquard_scale`)."""
        return jacquard_scale(self.input_size)

    def _split_text(self) -> str:
        limit = f", first {self.limit}" if self.limit else ""
        return f"{self.depth} depth, last {1 - self.train_fraction:.0%} held out{limit}"


PRESET_EXTRAS = ("object_set", "style", "sampling", "gripper")
"""The settings of a ``pegg-synth`` preset that :class:`SyntheticDataModule` takes as they are."""


class SyntheticDataModule(L.LightningDataModule):
    """A synthetic dataset generated on first use, then loaded like the real one.

    ``prepare_data`` calls ``pegg.data.synthetic.generate_dataset`` unless
    ``pegg.data.synthetic.dataset_exists(format, root)``; afterwards this module behaves exactly
    like :class:`JacquardDataModule` or :class:`CornellDataModule` (per ``format``) on ``root``,
    built with ``**kwargs``. ``seed`` seeds the wrapped module (epoch order, augmentation) and,
    unless ``scene_seed`` is given, the generation too (``scene_seed`` lets runs with different
    seeds share one dataset).
    ``camera_heights`` (metres, ``[min, max]``) and ``tilt`` (degrees) draw each scene's camera
    pose (``pegg.data.synthetic.Views``); ``workers`` processes generate the scenes.
    ``preset`` (a name of ``pegg.data.synthetic.PRESETS``, e.g. ``realistic``) generates what
    ``pegg-synth --preset NAME`` with the same ``--scenes --seed --size`` generates: its style,
    object set and labelling, and its ``objects``, ``background``, ``camera_heights`` and ``tilt``
    wherever those are left ``None`` (without a preset ``None`` means 1-3 objects, a
    ``cluttered`` background, the format's camera height and no tilt).

    A dataset already at ``root`` is reused only when its manifest records the generation
    arguments this module passes (:meth:`generation_arguments`, compared whole through
    ``pegg.data.synthetic.generation_arguments``); one generated with other arguments is refused
    with the differences named (:meth:`check_cached`), and one whose generation was stopped is
    generated again.
    """

    def __init__(
        self,
        root: str | Path,
        format: str = "jacquard",
        scenes: int = 240,
        seed: int = 0,
        size: int = 320,
        objects: Sequence[int] | None = None,
        background: str | None = None,
        camera_heights: Sequence[float] | None = None,
        tilt: float | None = None,
        workers: int = 1,
        scene_seed: int | None = None,
        preset: str | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__()
        if format not in SYNTHETIC_FORMATS:
            raise ValueError(
                f"unknown synthetic format {format!r}; expected one of: "
                f"{', '.join(SYNTHETIC_FORMATS)}"
            )
        wrapped = JacquardDataModule if format == "jacquard" else CornellDataModule
        allowed = set(inspect.signature(wrapped.__init__).parameters) - {"self", "root", "seed"}
        unknown = sorted(set(kwargs) - allowed)
        if unknown:
            raise TypeError(
                f"{wrapped.__name__} has no argument {', '.join(unknown)}; "
                f"expected some of: {', '.join(sorted(allowed))}"
            )
        self.root = Path(root).expanduser()
        self.format = format
        self.scenes = _positive_int("scenes", scenes)
        self.seed = int(seed)
        self.scene_seed = self.seed if scene_seed is None else int(scene_seed)
        self.size = _positive_int("size", size)
        self.preset = preset
        settings = self._preset_settings(preset, format)
        views = settings.pop("views", None)
        self.objects = tuple(int(n) for n in (objects or settings.pop("objects", (1, 3))))
        self.background = background or settings.pop("background", "cluttered")
        if camera_heights is None and views is not None:
            camera_heights = views.heights_m
        if tilt is None:
            tilt = views.max_tilt_deg if views is not None else 0.0
        # (min, max) metres; another length is refused by Views when generating
        self.camera_heights = cast(
            "tuple[float, float] | None",
            None if camera_heights is None else tuple(map(float, camera_heights)),
        )
        self.tilt = float(tilt)
        # the preset's other generation settings (style, object set, labelling), passed as is
        self._preset_extra = {k: settings[k] for k in PRESET_EXTRAS if k in settings}
        self.workers = _positive_int("workers", workers)
        self.modality = check_modality(kwargs.get("modality", "rgbd"))
        input_size = _positive_int("input_size", kwargs.get("input_size", 224))
        if format == "jacquard":
            check_fits(
                input_size,
                size,
                f"the synthetic images ({size}x{size})",
                f" or generate with size >= {input_size}",
            )
        self._wrapped_class = wrapped
        self._kwargs = kwargs
        self._module: GraspDataModule | None = None
        self.save_hyperparameters()

    @property
    def in_channels(self) -> int:
        """Network input channels of the modality (d 1, rgb 3, rgbd 4)."""
        return channels_for(self.modality)

    @staticmethod
    def _preset_settings(preset: str | None, fmt: str) -> dict[str, Any]:
        """A copy of the generation settings of ``preset`` (empty for ``None``), checked to
        be of layout ``fmt``."""
        if preset is None:
            return {}
        presets = importlib.import_module("pegg.data.synthetic").PRESETS
        if preset not in presets:
            raise ConfigError(
                f"data.preset={preset!r} is not a pegg-synth preset; expected one of: "
                f"{', '.join(sorted(presets))}"
            )
        settings = dict(presets[preset])
        if settings.pop("fmt") != fmt:
            raise ConfigError(
                f"data.preset={preset!r} generates the {presets[preset]['fmt']} layout; set "
                f"data.format={presets[preset]['fmt']}"
            )
        return settings

    @property
    def module(self) -> GraspDataModule:
        """The wrapped data module (built once the dataset exists)."""
        if self._module is None:
            self._module = self._wrapped_class(self.root, seed=self.seed, **self._kwargs)
        return self._module

    def generation_arguments(self) -> dict[str, Any]:
        """The arguments :meth:`prepare_data` passes to ``generate_dataset`` (with ``out`` and
        ``progress``)."""
        views = None
        if self.camera_heights is not None or self.tilt:
            synthetic = importlib.import_module("pegg.data.synthetic")
            views = synthetic.Views(heights_m=self.camera_heights, max_tilt_deg=self.tilt)
        return {
            "fmt": self.format,
            "scenes": self.scenes,
            "seed": self.scene_seed,
            "size": self.size,
            "objects": self.objects,
            "background": self.background,
            "views": views,
            "workers": self.workers,
            **self._preset_extra,
        }

    def check_cached(self) -> str:
        """What ``root`` holds: ``missing`` (nothing: generate it), ``incomplete`` (a stopped
        generation: generate it again), ``matching`` (generated with this module's arguments:
        reuse it) or ``foreign`` (a dataset not written by ``pegg-synth``: read as is). A
        complete ``pegg-synth`` dataset generated with other arguments raises
        :class:`~pegg.errors.ConfigError` naming each difference."""
        synthetic = importlib.import_module("pegg.data.synthetic")
        manifest = read_manifest(self.root)
        if manifest is None:
            return "foreign" if synthetic.dataset_exists(self.format, self.root) else "missing"
        try:
            check_complete(self.root)
        except IncompleteDatasetError:
            return "incomplete"
        wanted = synthetic.generation_arguments(**self.generation_arguments())
        differences = [
            f"{key}: {json.dumps(manifest.get(key))} in the dataset, {json.dumps(value)} asked"
            for key, value in wanted.items()
            if manifest.get(key) != value
        ]
        if differences:
            raise ConfigError(
                f"data.root={str(self.root)!r} holds a pegg-synth dataset generated with other "
                f"settings ({'; '.join(differences)}); point data.root at another folder (the "
                "dataset is generated there) or delete that one to generate it again"
            )
        return "matching"

    def prepare_data(self) -> None:
        """Generate the dataset unless a matching one exists (see :meth:`check_cached`), then
        prepare it like the real one."""
        state = self.check_cached()
        if state == "foreign":
            log.warning("%s was not written by pegg-synth: its settings are not checked", self.root)
        if state in ("missing", "incomplete"):
            if state == "incomplete":
                log.warning("%s holds a stopped generation; generating it again", self.root)
            synthetic = importlib.import_module("pegg.data.synthetic")
            synthetic.generate_dataset(
                out=self.root,
                progress=True,
                overwrite=state == "incomplete",
                **self.generation_arguments(),
            )
        self.module.prepare_data()

    def setup(self, stage: str | None = None) -> None:
        self.check_cached()
        self.module.setup(stage)

    def train_dataloader(self) -> DataLoader:
        return self.module.train_dataloader()

    def val_dataloader(self) -> DataLoader:
        return self.module.val_dataloader()

    def test_dataloader(self) -> DataLoader:
        return self.module.test_dataloader()

    @property
    def train_dataset(self) -> GraspDataset | None:
        return self._module.train_dataset if self._module else None

    @property
    def val_dataset(self) -> GraspDataset | None:
        return self._module.val_dataset if self._module else None

    @property
    def test_dataset(self) -> GraspDataset | None:
        return self._module.test_dataset if self._module else None

    def training_scale(self) -> TrainingScale | None:
        """Metres per input pixel of this set (:func:`pegg.scale.synthetic_scale`), from the
        generated ``camera.json`` and the camera heights and tilt of the generation (``None``
        for a set without ``camera.json``: not written by ``pegg-synth``)."""
        path = self.root / CAMERA_FILE
        if not path.is_file():
            log.warning("%s: no %s, so the training scale is not recorded", self.root, CAMERA_FILE)
            return None
        try:
            camera = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as error:
            raise DataError(f"{path}: cannot read the synthetic set's camera ({error})") from None
        input_size = int(self._kwargs.get("input_size", 224))
        return synthetic_scale(camera, self.format, input_size, self.camera_heights, self.tilt)

    def describe(self) -> str:
        """One line: the generation settings and the wrapped module's summary."""
        head = (
            f"synthetic {self.format} ({self.scenes} scenes, seed {self.scene_seed}, "
            f"{f'{self.size} px, ' if self.format == 'jacquard' else ''}"
            f"{self.objects[0]}-{self.objects[-1]} objects, {self.background})"
        )
        if self._module is None:
            return f"{head} at {self.root}: not prepared yet"
        return f"{head}: {self._module.describe()}"
