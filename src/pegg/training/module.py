"""``GraspModule``: any registered grasp network and loss as a LightningModule."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import lightning as L
import torch
from lightning.pytorch.trainer.states import TrainerFn
from omegaconf import DictConfig, OmegaConf

from pegg.card import CARD_KEY, CardError, NetworkCard, Provenance
from pegg.detection import PeakSettings, predict_grasps
from pegg.errors import TrainingDiverged
from pegg.losses import build_loss
from pegg.metrics import RectangleMetric
from pegg.models import ModelInputError, build_model, check_in_channels
from pegg.scale import TrainingScale


def _plain(value: Any) -> Any:
    """Config nodes as plain containers, so checkpoints hold no OmegaConf objects."""
    if isinstance(value, DictConfig):
        return OmegaConf.to_container(value, resolve=True)
    return dict(value) if isinstance(value, Mapping) else value


def _model_options(model: dict[str, Any], modality: str) -> dict[str, Any]:
    """``model`` with ``in_channels`` set from ``modality``; a contradicting value is a
    ``ValueError`` (:func:`pegg.models.check_in_channels`)."""
    try:
        channels = check_in_channels(model.get("in_channels"), modality)
    except ModelInputError as err:
        raise ValueError(f"model.in_channels={err}") from None
    options = {k: v for k, v in model.items() if k != "in_channels"}
    return {"name": model.get("name"), "in_channels": channels, **options}


class GraspModule(L.LightningModule):
    """Trains a grasp network on ``(x, target)`` batches and scores it with the rectangle metric.

    Args:
        model: ``build_model`` keyword arguments: ``name`` and model options. ``in_channels``
            follows from ``modality`` (``pegg.data.normalise.channels_for``); it may be given
            only with that value (checkpoints store it).
        loss: ``build_loss`` keyword arguments: ``name`` (``smooth_l1`` or ``mse``) and options.
        lr: Adam learning rate.
        weight_decay: Adam weight decay.
        lr_step: epochs between learning-rate decays (``None``: constant rate).
        lr_milestones: epochs at which the rate decays instead (``MultiStepLR``): counted from
            0 like Lightning's, the rate is multiplied by ``lr_gamma`` once ``m`` epochs are done
            for each milestone ``m``. Not together with ``lr_step``.
        lr_gamma: decay factor of each step or milestone.
        modality: input modality the network is trained on (``d``, ``rgb``, ``rgbd``); stored
            in the checkpoint so evaluation can refuse data of another modality.
        input_size: side of the square input in pixels (stored for the same reason).
        channels_last: keep the network and its inputs in ``channels_last`` memory format
            (faster with bf16 on CPUs with AMX and on tensor-core GPUs).
        detection: ``detect_grasps`` options for scoring and prediction (``k``,
            ``min_distance``, ``threshold``).
        metric: ``RectangleMetric`` options (``iou_threshold``, ``angle_threshold``, ``iou``).
    """

    #: Where an imported network came from (set by :func:`pegg.training.import_weights`).
    imported_from: dict[str, Any]

    def __init__(
        self,
        model: Mapping[str, Any],
        loss: Mapping[str, Any] | None = None,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        lr_step: int | None = None,
        lr_gamma: float = 0.5,
        lr_milestones: Sequence[int] | None = None,
        modality: str = "rgbd",
        input_size: int = 224,
        channels_last: bool = False,
        detection: Mapping[str, Any] | None = None,
        metric: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__()
        milestones = None if lr_milestones is None else [int(m) for m in lr_milestones]
        if milestones is not None and (lr_step or milestones != sorted(set(milestones))):
            raise ValueError(
                f"lr_milestones={lr_milestones!r}: give increasing epochs, and not together with "
                f"lr_step={lr_step!r}"
            )
        model, loss = _model_options(_plain(model), modality), _plain(loss) or {"name": "smooth_l1"}
        detection, metric = _plain(detection) or {}, _plain(metric) or {}
        self.save_hyperparameters(
            {
                "model": model,
                "loss": loss,
                "lr": lr,
                "weight_decay": weight_decay,
                "lr_step": lr_step,
                "lr_gamma": lr_gamma,
                "lr_milestones": milestones,
                "modality": modality,
                "input_size": input_size,
                "channels_last": channels_last,
                "detection": detection,
                "metric": metric,
            }
        )
        self.net = build_model(**model)
        self.criterion = build_loss(**loss)
        if channels_last:
            # torch's stubs for Module.to omit the memory_format keyword it takes
            self.net = self.net.to(memory_format=torch.channels_last)  # type: ignore[call-overload]
        self.val_metric = self.make_metric()
        self.test_metric = self.make_metric()
        #: Metres per input pixel of the training data (:mod:`pegg.scale`): taken from the
        #: datamodule's ``training_scale()`` when fitting starts, saved in checkpoints as
        #: ``pegg_scale``; ``None`` when unknown.
        self.training_scale: TrainingScale | None = None
        #: The depth images (``perfect`` / ``stereo``) and hole rule (``fill`` / ``keep``) of
        #: the training data, from the datamodule when fitting starts (Cornell-layout data has
        #: no depth choice: perfect, filled).
        self.training_depth, self.training_holes = "perfect", "fill"
        #: Where the network came from (:class:`pegg.card.Provenance`; the training run sets
        #: its commands and config hash).
        self.provenance = Provenance()

    def setup(self, stage: str) -> None:
        """When fitting, record the datamodule's training scale, depth and hole rule."""
        datamodule = getattr(self._trainer, "datamodule", None) if self._trainer else None
        if stage != "fit" or datamodule is None:
            return
        if hasattr(datamodule, "training_scale"):
            self.training_scale = datamodule.training_scale()
        self.training_depth = str(getattr(datamodule, "depth", "perfect"))
        self.training_holes = str(getattr(datamodule, "holes", "fill"))

    def card(self) -> NetworkCard:
        """The network card of this module (:mod:`pegg.card`): its hyperparameters and what
        it recorded of its training data and provenance."""
        hp = self.hparams
        options = {k: v for k, v in dict(hp["model"]).items() if k not in ("name", "in_channels")}
        try:
            peaks = PeakSettings.from_json(dict(hp["detection"]), "module.detection")
        except ValueError as error:
            raise CardError(str(error)) from None
        return NetworkCard(
            model=str(hp["model"]["name"]),
            modality=str(hp["modality"]),
            input_size=int(hp["input_size"]),
            options=options,
            scale=self.training_scale,
            depth=self.training_depth,
            holes=self.training_holes,
            detection=peaks,
            provenance=self.provenance,
        )

    def take_card(self, card: NetworkCard, where: str) -> None:
        """Take the training record of ``card`` (scale, depth, hole rule, provenance); a
        :class:`~pegg.card.CardError` naming ``where`` when it describes another network than
        this module's hyperparameters."""
        theirs, own = card.to_json(), self.card().to_json()  # JSON: tuples and lists alike
        for name in ("model", "options", "modality", "input_size", "detection"):
            if theirs[name] != own[name]:
                raise CardError(
                    f"{where}: its card's {name} {theirs[name]!r} differs from its "
                    f"hyper-parameters' {own[name]!r}"
                )
        self.training_scale = card.scale
        self.training_depth, self.training_holes = card.depth, card.holes
        self.provenance = card.provenance

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint[CARD_KEY] = self.card().to_json()

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        if CARD_KEY in checkpoint:
            self.take_card(NetworkCard.from_json(checkpoint[CARD_KEY], CARD_KEY), CARD_KEY)

    def make_metric(self, **overrides: Any) -> RectangleMetric:
        """A fresh ``RectangleMetric`` with this module's metric and peak-detection settings."""
        detection = {k: v for k, v in self.hparams["detection"].items() if k != "k"}
        return RectangleMetric(**{**detection, **self.hparams["metric"], **overrides})

    def forward(self, x: torch.Tensor):
        if self.hparams["channels_last"]:
            x = x.contiguous(memory_format=torch.channels_last)
        return self.net(x)

    def _check_finite(self, loss: torch.Tensor, batch: Mapping[str, Any], stage: str) -> None:
        """While fitting, stop at a non-finite loss, before it reaches the weights or a
        checkpoint: :class:`~pegg.errors.TrainingDiverged` naming the global step, the epoch,
        the batch and its sample indices (the processes of a DDP run agree first)."""
        if self._trainer is None or self.trainer.state.fn != TrainerFn.FITTING:
            return
        finite = bool(torch.isfinite(loss.detach()).all())
        if self.trainer.strategy.reduce_boolean_decision(finite, all=True):
            return
        where = "training" if stage == "train" else "validation"
        samples = batch.get("index")
        listed = "" if samples is None else f", samples {self._sample_names(samples, stage)}"
        raise TrainingDiverged(
            f"non-finite loss ({float(loss.detach()):g}) in {where} at global step "
            f"{self.trainer.global_step} (epoch {self.current_epoch}{listed}); lower module.lr "
            "or check these samples; the run folder keeps the last finite checkpoint"
        )

    def _sample_names(self, samples: Any, stage: str) -> str:
        """The batch's samples: positions in their split's dataset, with the sample names where
        the dataset has them (``sample_name``), e.g. ``3 (0_obj0), 1 (1_obj1)``."""
        positions = torch.as_tensor(samples).tolist()
        trainer = self.trainer
        loaders = trainer.train_dataloader if stage == "train" else trainer.val_dataloaders
        loader = loaders[0] if isinstance(loaders, list | tuple) else loaders
        dataset = getattr(loader, "dataset", None)
        if dataset is None or not hasattr(dataset, "sample_name"):
            return ", ".join(map(str, positions))
        return ", ".join(f"{i} ({dataset.sample_name(i)})" for i in positions)

    def _shared_step(self, batch: Mapping[str, Any], stage: str):
        pred = self(batch["x"])
        total, terms = self.criterion(pred, batch["target"])
        if stage in ("train", "val"):
            self._check_finite(total, batch, stage)
        batch_size = batch["x"].shape[0]
        on_step = stage == "train"
        # validation and test losses are means over every process's images under DDP
        sync = stage != "train"
        self.log(
            f"{stage}/loss",
            total,
            prog_bar=True,
            on_step=on_step,
            on_epoch=True,
            batch_size=batch_size,
            sync_dist=sync,
        )
        for name, value in terms.items():
            self.log(
                f"{stage}/loss_{name}",
                value,
                on_step=False,
                on_epoch=True,
                batch_size=batch_size,
                sync_dist=sync,
            )
        return total, pred

    def training_step(self, batch: Mapping[str, Any], batch_idx: int) -> torch.Tensor:
        total, _ = self._shared_step(batch, "train")
        return total

    def _score(self, batch: Mapping[str, Any], stage: str, metric: RectangleMetric) -> dict:
        _, pred = self._shared_step(batch, stage)
        quality, angle, opening_px, grasps = metric.detect([p.float() for p in pred])
        metric.update(quality, angle, opening_px, batch["rects"], grasps)
        self.log(
            f"{stage}/acc",
            metric,
            prog_bar=True,
            on_step=False,
            on_epoch=True,
            batch_size=batch["x"].shape[0],
        )
        return {"quality": quality, "angle": angle, "opening_px": opening_px}

    def validation_step(self, batch: Mapping[str, Any], batch_idx: int) -> dict:
        return self._score(batch, "val", self.val_metric)

    def test_step(self, batch: Mapping[str, Any], batch_idx: int) -> dict:
        return self._score(batch, "test", self.test_metric)

    def predict_step(self, batch: Mapping[str, Any], batch_idx: int) -> list:
        """Detected grasps (one ``pegg.geometry.Grasps`` per image, best first)."""
        x = batch["x"] if isinstance(batch, Mapping) else batch
        return predict_grasps(self(x), **self.hparams["detection"])

    def configure_optimizers(self):
        optimizer = torch.optim.Adam(
            self.parameters(), lr=self.hparams["lr"], weight_decay=self.hparams["weight_decay"]
        )
        gamma = self.hparams["lr_gamma"]
        scheduler: torch.optim.lr_scheduler.LRScheduler
        if self.hparams["lr_milestones"]:
            scheduler = torch.optim.lr_scheduler.MultiStepLR(
                optimizer, milestones=self.hparams["lr_milestones"], gamma=gamma
            )
        elif self.hparams["lr_step"]:
            scheduler = torch.optim.lr_scheduler.StepLR(
                optimizer, step_size=self.hparams["lr_step"], gamma=gamma
            )
        else:
            return optimizer
        return {
            "optimizer": optimizer,
            "lr_scheduler": {"scheduler": scheduler, "interval": "epoch"},
        }
