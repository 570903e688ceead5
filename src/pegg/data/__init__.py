"""Grasp datasets: Cornell and Jacquard readers, normalisation, augmentation, splits and
LightningDataModules (``docs/protocol.md`` sections 2-5).

The data modules import Lightning, so they load on first use:
``from pegg.data import CornellDataModule`` works as usual.
"""

from __future__ import annotations

from typing import Any

from pegg.data.augment import Augmentation
from pegg.data.cornell import CornellDataset, pcd_to_depth, read_cornell_grasps, read_pcd
from pegg.data.dataset import EpochSampler, GraspDataset, collate_grasps
from pegg.data.jacquard import JacquardDataset, read_jacquard_grasps
from pegg.data.normalise import MODALITIES, channels_for, make_input
from pegg.data.splits import image_wise_split, object_wise_split, split_indices

_DATAMODULES = ("CornellDataModule", "GraspDataModule", "JacquardDataModule", "SyntheticDataModule")

__all__ = [
    "MODALITIES",
    "Augmentation",
    "CornellDataset",
    "EpochSampler",
    "GraspDataset",
    "JacquardDataset",
    "channels_for",
    "collate_grasps",
    "image_wise_split",
    "make_input",
    "object_wise_split",
    "pcd_to_depth",
    "read_cornell_grasps",
    "read_jacquard_grasps",
    "read_pcd",
    "split_indices",
    *_DATAMODULES,
]


def __getattr__(name: str) -> Any:
    if name in _DATAMODULES:
        from pegg.data import datamodules

        return getattr(datamodules, name)
    raise AttributeError(f"module 'pegg.data' has no attribute {name!r}")
