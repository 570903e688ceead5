"""Grasp datasets: Cornell and Jacquard readers, normalisation, augmentation, splits and
LightningDataModules (``docs/protocol.md`` sections 2-5).

Every name loads on first use (:mod:`pegg.lazy`; the data modules import Lightning):
``from pegg.data import CornellDataModule`` works as usual.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.lazy import lazy_exports

if TYPE_CHECKING:
    from pegg.data.augment import Augmentation
    from pegg.data.cornell import CornellDataset, pcd_to_depth, read_cornell_grasps, read_pcd
    from pegg.data.datamodules import (
        CornellDataModule,
        GraspDataModule,
        JacquardDataModule,
        SyntheticDataModule,
    )
    from pegg.data.dataset import EpochSampler, GraspDataset, collate_grasps
    from pegg.data.jacquard import JacquardDataset, read_jacquard_grasps
    from pegg.data.modalities import MODALITIES
    from pegg.data.normalise import channels_for, make_input
    from pegg.data.splits import image_wise_split, object_wise_split, split_indices

#: Each public name and the module it is imported from on first use (:mod:`pegg.lazy`).
_EXPORTS = {
    "MODALITIES": "pegg.data.modalities",
    "Augmentation": "pegg.data.augment",
    "CornellDataset": "pegg.data.cornell",
    "EpochSampler": "pegg.data.dataset",
    "GraspDataset": "pegg.data.dataset",
    "JacquardDataset": "pegg.data.jacquard",
    "channels_for": "pegg.data.normalise",
    "collate_grasps": "pegg.data.dataset",
    "image_wise_split": "pegg.data.splits",
    "make_input": "pegg.data.normalise",
    "object_wise_split": "pegg.data.splits",
    "pcd_to_depth": "pegg.data.cornell",
    "read_cornell_grasps": "pegg.data.cornell",
    "read_jacquard_grasps": "pegg.data.jacquard",
    "read_pcd": "pegg.data.cornell",
    "split_indices": "pegg.data.splits",
    "CornellDataModule": "pegg.data.datamodules",
    "GraspDataModule": "pegg.data.datamodules",
    "JacquardDataModule": "pegg.data.datamodules",
    "SyntheticDataModule": "pegg.data.datamodules",
}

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
    "CornellDataModule",
    "GraspDataModule",
    "JacquardDataModule",
    "SyntheticDataModule",
]

__getattr__ = lazy_exports(__name__, _EXPORTS)
