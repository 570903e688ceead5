"""Synthetic grasp datasets: pybullet tabletop scenes with antipodal grasp labels, written in
the Jacquard or Cornell layout (``pegg-synth``; see ``docs/synthetic.md``)."""

from pegg.data.synthetic.generator import GenerationReport, dataset_exists, generate_dataset

__all__ = ["GenerationReport", "dataset_exists", "generate_dataset"]
