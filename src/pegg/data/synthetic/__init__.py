"""Synthetic grasp datasets: scenes of the pybullet tabletop world (:mod:`pegg.world`) labelled
with antipodal grasps (:mod:`pegg.labeller`), written in the Jacquard or Cornell layout
(``pegg-synth``; see ``docs/synthetic.md``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.lazy import lazy_exports

if TYPE_CHECKING:
    from pegg.data.synthetic.generator import (
        PRESETS,
        GenerationReport,
        Views,
        dataset_exists,
        generate_dataset,
        generation_arguments,
    )

#: Each public name and the module it is imported from on first use (:mod:`pegg.lazy`).
_EXPORTS = {
    "PRESETS": "pegg.data.synthetic.generator",
    "GenerationReport": "pegg.data.synthetic.generator",
    "Views": "pegg.data.synthetic.generator",
    "dataset_exists": "pegg.data.synthetic.generator",
    "generate_dataset": "pegg.data.synthetic.generator",
    "generation_arguments": "pegg.data.synthetic.generator",
}

__all__ = [
    "PRESETS",
    "GenerationReport",
    "Views",
    "dataset_exists",
    "generate_dataset",
    "generation_arguments",
]


__getattr__ = lazy_exports(__name__, _EXPORTS)
