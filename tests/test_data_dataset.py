"""Shared dataset machinery: items, batching, epoch sampling, workers."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch
from datasets_fixtures import make_jacquard
from torch.utils.data import DataLoader

from pegg.data.dataset import EpochSampler, collate_grasps
from pegg.data.jacquard import JacquardDataset
from pegg.encoding import grasp_targets

# --- items, batches, sampling --------------------------------------------------------------------


@pytest.fixture
def dataset(tmp_path):
    make_jacquard(tmp_path, count=6, size=64)
    return JacquardDataset(tmp_path, input_size=32, modality="rgbd", augment=True, seed=5)


def test_item_target_is_drawn_from_its_own_rectangles(dataset):
    item = dataset[(3, 1, 0)]
    assert item["x"].dtype == torch.float32 and item["x"].shape == (4, 32, 32)
    expected = grasp_targets(item["rects"].numpy(), 32)
    np.testing.assert_array_equal(item["target"].numpy(), expected)
    assert item["target"][0].sum() > 0


def test_augmentation_is_reproducible_per_key_and_changes_with_the_epoch(dataset):
    first, again = dataset[(2, 0, 0)], dataset[(2, 0, 0)]
    assert torch.equal(first["x"], again["x"]) and torch.equal(first["rects"], again["rects"])
    others = [dataset[(2, epoch, 0)]["rects"] for epoch in range(1, 4)]
    assert any(not torch.allclose(first["rects"], other) for other in others)


def test_unaugmented_subset_matches_the_plain_view(dataset):
    subset = dataset.subset([4, 1], augment=False)
    item = subset[0]
    assert item["index"] == 0 and len(subset) == 2
    np.testing.assert_allclose(item["rects"].numpy(), dataset.samples[4].rects / 2, atol=1e-5)
    assert subset.sample_name(1) == dataset.sample_name(1)


def test_out_of_range_index_raises_index_error(dataset):
    with pytest.raises(IndexError, match="index 6 out of range for 6 samples"):
        dataset[6]


def test_collate_stacks_tensors_and_keeps_rectangles_as_a_list(dataset):
    batch = collate_grasps([dataset[0], dataset[5]])
    assert batch["x"].shape == (2, 4, 32, 32) and batch["target"].shape == (2, 4, 32, 32)
    assert batch["index"].tolist() == [0, 5] and batch["index"].dtype == torch.int64
    assert isinstance(batch["rects"], list) and [r.shape for r in batch["rects"]] == [(2, 4, 2)] * 2


def test_epoch_sampler_is_a_seeded_permutation_per_epoch():
    sampler = EpochSampler(5, seed=1)
    first = list(sampler)
    second = list(sampler)  # the epoch advances when nobody calls set_epoch
    assert sorted(i for i, _, _ in first) == list(range(5)) and {e for _, e, _ in first} == {0}
    assert {e for _, e, _ in second} == {1}
    sampler.set_epoch(0)
    assert list(sampler) == first


def test_epoch_sampler_draws_fixed_length_epochs_from_successive_permutations():
    keys = list(EpochSampler(4, seed=0, num_samples=10))
    assert len(keys) == 10 and len(EpochSampler(4, num_samples=10)) == 10
    assert [d for _, _, d in keys] == [0] * 4 + [1] * 4 + [2] * 2
    assert sorted(i for i, _, d in keys if d == 1) == [0, 1, 2, 3]


def test_dataset_survives_pickling(dataset):
    clone = pickle.loads(pickle.dumps(dataset))
    assert torch.equal(clone[(1, 2, 0)]["x"], dataset[(1, 2, 0)]["x"])


def test_two_workers_give_the_same_batches_as_none(dataset):
    def batches(workers):
        loader = DataLoader(
            dataset,
            batch_size=3,
            sampler=EpochSampler(6, seed=2),
            num_workers=workers,
            collate_fn=collate_grasps,
        )
        return list(loader)

    serial, parallel = batches(0), batches(2)
    for a, b in zip(serial, parallel, strict=True):
        assert torch.equal(a["x"], b["x"]) and torch.equal(a["index"], b["index"])
