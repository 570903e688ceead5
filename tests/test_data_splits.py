"""Splits: image-wise (seeded shuffle) and object-wise (contiguous blocks, rotating folds)."""

from __future__ import annotations

import pytest

from pegg.data.splits import image_wise_split, num_folds, object_wise_split, split_indices


def test_object_wise_fold_zero_holds_out_the_last_block():
    train, held = object_wise_split(20, 0.9)
    assert train == list(range(18)) and held == [18, 19]


def test_object_wise_folds_rotate_the_held_out_block():
    assert object_wise_split(20, 0.9, fold=1)[1] == [0, 1]
    assert object_wise_split(20, 0.9, fold=2)[1] == [2, 3]
    assert object_wise_split(20, 0.75, fold=3)[1] == [10, 11, 12, 13, 14]


@pytest.mark.parametrize("n, fraction", [(885, 0.9), (23, 0.8), (10, 0.5)])
def test_each_split_is_disjoint_and_covering(n, fraction):
    for split in ("object", "image"):
        for fold in range(num_folds(n, fraction)):
            train, held = split_indices(n, split, fraction, fold, seed=3)
            assert not set(train) & set(held)
            assert sorted(train + held) == list(range(n))
            assert len(train) == int(fraction * n)


def test_folds_together_hold_out_every_sample():
    n = 885  # Cornell: 89 held out per fold, 10 folds
    assert num_folds(n, 0.9) == 10
    held = set()
    for fold in range(10):
        held |= set(object_wise_split(n, 0.9, fold)[1])
    assert held == set(range(n))


def test_image_wise_split_is_a_seeded_shuffle():
    a, b, c = (image_wise_split(50, 0.9, seed=s)[1] for s in (1, 1, 2))
    assert a == b and a != c
    assert a != list(range(45, 50))  # not the contiguous block


def test_fold_out_of_range_is_refused():
    with pytest.raises(ValueError, match=r"fold must be an integer in \[0, 9\]"):
        object_wise_split(885, 0.9, fold=10)


def test_too_few_samples_are_refused():
    with pytest.raises(ValueError, match="cannot split 1 samples"):
        object_wise_split(1, 0.9)


def test_unknown_split_lists_the_choices():
    with pytest.raises(ValueError, match="unknown split 'random'; expected one of: object, image"):
        split_indices(10, "random")
