"""Synthetic grasp datasets: scenes of the pybullet tabletop world (:mod:`pegg.world`) labelled
with antipodal grasps (:mod:`pegg.labeller`), written in the Jacquard or Cornell layout
(``pegg-synth``; see ``docs/synthetic.md``)."""

from pegg.data.synthetic.generator import (
    PRESETS,
    GenerationReport,
    Views,
    dataset_exists,
    generate_dataset,
    generation_arguments,
)

__all__ = [
    "PRESETS",
    "GenerationReport",
    "Views",
    "dataset_exists",
    "generate_dataset",
    "generation_arguments",
]
