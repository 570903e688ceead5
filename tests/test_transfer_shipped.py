"""Each shipped ``real_*`` network's transfer score on freshly generated scenes (slow): the top-1
plausible rate (the score with the depth rules, :mod:`pegg.plausibility`) through the
metric-scale path, with the jaw and executability checks (``metric``, what ``pegg-predict``
gives) and without them (``metric_unchecked``: the network's own openings), on 12 new scenes
of every held-out transfer set, stays within 20 points of what was measured on the code that
ships it, and so does the best ``sim_*`` network beside them."""

from __future__ import annotations

import pytest

from pegg.transfer.benchmark import run_benchmark, summarise
from pegg.transfer.scoring import NetworkEntry
from pegg.transfer.sets import ensure_set

pytestmark = pytest.mark.slow

HELD_OUT = ("transfer_sensor", "transfer_distance", "transfer_table", "transfer_objects")
SCENES, SEED = 12, 101  # not the benchmark's seed 20: scenes no number was tuned on
PATHS = ("metric", "metric_unchecked")
MEASURED = {  # top-1 plausible (metric, metric_unchecked), mean of the held-out sets
    "real_pegg_rgbd": (0.750, 0.292),
    "real_grconvnet_rgbd": (0.938, 0.417),
    "real_ggcnn2_rgbd": (0.771, 0.250),
    "real_pegg_d": (0.854, 0.167),
    "sim_pegg_rgbd": (0.625, 0.354),  # the best sim_* network, beside them
}


@pytest.fixture(scope="module")
def scores(tmp_path_factory):
    data = tmp_path_factory.mktemp("transfer_sets")
    sets = [ensure_set(name, data, SCENES, SEED, progress=False) for name in HELD_OUT]
    networks = [NetworkEntry(name, f"pretrained:{name}") for name in MEASURED]
    summaries = summarise(run_benchmark(sets, networks, oracle=False, progress=False))
    means = {}
    for name in MEASURED:
        for path in PATHS:
            rows = [s for s in summaries if s.network == name and s.path == path]
            assert len(rows) == len(HELD_OUT)
            means[name, path] = sum(r.top1_plausible for r in rows) / len(rows)
    return means


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("name", sorted(MEASURED))
def test_a_real_network_keeps_its_transfer_score_on_fresh_scenes(scores, name, path):
    measured = MEASURED[name][PATHS.index(path)]
    assert scores[name, path] >= measured - 0.20, f"{name} {path}: {scores[name, path]:.3f}"
