"""Peak detection on post-processed maps and the raw-maps-to-grasps path (docs/protocol.md
section 8)."""

import math

import numpy as np
import pytest
import torch
from scipy import ndimage as ndi
from skimage.feature import peak_local_max

from pegg.detection import detect_grasps, max_filter, predict_grasps, spread_grasps
from pegg.encoding import postprocess


def test_max_filter_matches_scipy():
    x = np.random.default_rng(2).normal(size=(2, 37, 45)).astype(np.float32)
    got = max_filter(torch.from_numpy(x), 6).numpy()
    for i in range(2):
        np.testing.assert_array_equal(got[i], ndi.maximum_filter(x[i], size=13, mode="nearest"))


def blob_map(peaks, size=96, sigma=4.0) -> torch.Tensor:
    """(1, size, size) sum of Gaussian blobs ``(row, col, height)``."""
    rr, cc = np.mgrid[0:size, 0:size]
    q = sum(h * np.exp(-((rr - r) ** 2 + (cc - c) ** 2) / (2 * sigma**2)) for r, c, h in peaks)
    return torch.from_numpy(np.asarray(q, dtype=np.float32))[None]


def test_detected_grasp_takes_its_values_at_the_peak():
    q = blob_map([(40, 55, 0.9)])
    angle = torch.linspace(-1, 1, 96 * 96).reshape(1, 96, 96)
    opening = torch.arange(96 * 96, dtype=torch.float32).reshape(1, 96, 96) / 100
    (g,) = detect_grasps(q, angle, opening)
    assert g.centres.tolist() == [[40.0, 55.0]]
    assert g.angles.item() == angle[0, 40, 55].item()
    assert g.openings.item() == opening[0, 40, 55].item()
    assert g.jaws.item() == pytest.approx(opening[0, 40, 55].item() / 2)
    assert g.quality.item() == pytest.approx(0.9)


def test_peak_closer_than_min_distance_to_the_border_is_ignored():
    q = blob_map([(10, 48, 1.0), (50, 48, 0.6)])
    (g,) = detect_grasps(q, q, q, k=5)
    assert g.centres.tolist() == [[50.0, 48.0]]


def test_no_peak_above_threshold_gives_an_empty_result():
    low = blob_map([(32, 32, 0.15)], size=64)
    q = torch.cat([low, torch.zeros(1, 64, 64), torch.full((1, 64, 64), 0.5)])
    grasps = detect_grasps(q, q, q, k=3)  # below the threshold; constant; constant
    assert [len(g) for g in grasps] == [0, 0, 0]
    assert grasps[0].centres.shape == (0, 2) and grasps[0].quality.shape == (0,)


def test_images_of_a_batch_are_detected_independently():
    q = torch.cat([blob_map([(30, 30, 0.8)]), torch.zeros(1, 96, 96), blob_map([(60, 70, 0.5)])])
    grasps = detect_grasps(q, q, q)
    assert [g.centres.tolist() for g in grasps] == [[[30.0, 30.0]], [], [[60.0, 70.0]]]


def test_equal_peaks_closer_than_min_distance_keep_the_first_in_row_major_order():
    q = torch.zeros(1, 96, 96)
    q[0, 40, 50] = q[0, 40, 35] = q[0, 70, 70] = 0.5
    (g,) = detect_grasps(q, q, q, k=5)
    assert g.centres.tolist() == [[40.0, 35.0], [70.0, 70.0]]


def random_maps(n: int, seed: int):
    """Smoothed random maps in [0, 1], a third with plateaus and a third quantised (ties)."""
    rng = np.random.default_rng(seed)
    for i in range(n):
        size = int(rng.integers(48, 97))
        x = ndi.gaussian_filter(rng.normal(size=(size, size)), rng.uniform(1, 4))
        x = (x - x.min()) / (x.max() - x.min())
        if i % 3 == 1:
            x = np.clip(1.6 * x, 0, 1)
        elif i % 3 == 2:
            x = np.round(x * 6) / 6
        yield x.astype(np.float32), int(rng.choice([3, 8, 20])), float(rng.choice([0.2, 0.5]))


@pytest.mark.parametrize("k", [1, 5])
def test_peaks_match_scikit_image_peak_local_max(k):
    for x, min_distance, threshold in random_maps(60, seed=k):
        want = peak_local_max(x, min_distance=min_distance, threshold_abs=threshold, num_peaks=k)
        t = torch.from_numpy(x)[None]
        (g,) = detect_grasps(t, t, t, k=k, min_distance=min_distance, threshold=threshold)
        np.testing.assert_array_equal(g.centres.long().numpy().reshape(-1, 2), want)


def test_protocol_defaults_match_scikit_image():
    for x, _, _ in random_maps(12, seed=7):
        want = peak_local_max(x, min_distance=20, threshold_abs=0.2, num_peaks=1)
        t = torch.from_numpy(x)[None]
        np.testing.assert_array_equal(
            detect_grasps(t, t, t)[0].centres.numpy().reshape(-1, 2), want
        )


def test_predict_grasps_is_postprocess_then_detect():
    rng = np.random.default_rng(3)
    raw = [torch.from_numpy(rng.uniform(0, 1, (2, 1, 64, 64)).astype(np.float32)) for _ in range(4)]
    raw[0] = torch.cat([blob_map([(30, 33, 0.9)], size=64), blob_map([(25, 40, 0.8)], size=64)])
    got = predict_grasps(raw, k=2)
    want = detect_grasps(*postprocess(*raw), k=2)
    for g, w in zip(got, want, strict=True):
        assert torch.equal(g.centres, w.centres) and torch.equal(g.openings, w.openings)
    assert got[0].centres.tolist()[0] == [30.0, 33.0]


def test_batched_peak_detection_for_gpus_equals_the_per_image_path():
    """CUDA maps are detected all at once in torch, CPU maps one image at a time: same peaks."""
    from pegg.detection import _batch_peaks

    for x, min_distance, threshold in random_maps(30, seed=11):
        t = torch.from_numpy(x)[None]
        for k in (1, 4):
            (g,) = detect_grasps(t, t, t, k=k, min_distance=min_distance, threshold=threshold)
            limit = torch.full((1,), threshold)
            _, peaks, counts = _batch_peaks(t, limit, k, min_distance, math.inf)
            assert counts == [len(g)] and torch.equal(g.centres.long(), peaks)


def test_spread_grasps_cover_a_ridge_that_has_one_peak():
    """Every pixel is a candidate, not only the local maxima: along the ridge's slopes too."""
    # a ridge along row 40 (quality 0.5 at its ends, 0.9 at col 48) has one local maximum
    rr, cc = np.mgrid[0:96, 0:96]
    q = (
        (0.9 - 0.4 * np.abs(cc - 48) / 40)
        * np.exp(-((rr - 40) ** 2) / 8.0)
        * (np.abs(cc - 48) <= 40)
    )
    q = q.astype(np.float32)[None]
    angle = (cc / 100.0).astype(np.float32)[None]
    opening = np.full((1, 96, 96), 12.0, np.float32)
    (peaks,) = detect_grasps(
        *(torch.from_numpy(m) for m in (q, angle, opening)), k=10, min_distance=6
    )
    assert peaks.centres.tolist() == [[40.0, 48.0]]
    (g,) = spread_grasps(q, angle, opening, k=10, spacing=6, threshold=0.6)
    assert g.centres[0].tolist() == [40.0, 48.0]  # the peak first
    # the best pixel of each 6 px cell (cells from col 6 on: 6-11, 12-17, ...), then spaced
    assert sorted(g.centres[:, 1].tolist()) == [
        23.0,
        29.0,
        35.0,
        41.0,
        48.0,
        54.0,
        60.0,
        66.0,
        72.0,
    ]
    assert np.all(g.centres[:, 0] == 40.0) and np.all(g.quality > 0.6)
    assert np.all(np.diff(g.quality) <= 0)
    np.testing.assert_allclose(g.angles, g.centres[:, 1] / 100.0, rtol=1e-6)
    assert np.all(g.openings == 12.0) and np.all(g.jaws == 6.0)
    (few,) = spread_grasps(q, angle, opening, k=3, spacing=6, threshold=0.6)
    assert len(few) == 3


def test_spread_grasps_keep_off_the_border_band():
    q = np.zeros((1, 32, 32), np.float32)
    q[0, 2, 16], q[0, 16, 16] = 0.9, 0.5  # the better one within the 4 px border band
    (g,) = spread_grasps(q, q, q, k=5, spacing=4, threshold=0.2)
    assert g.centres.tolist() == [[16.0, 16.0]]
