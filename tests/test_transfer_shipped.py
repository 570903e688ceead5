"""Each shipped ``real_*`` network's transfer score on freshly generated scenes (slow): the top-1
plausible rate through the metric-scale path, on 12 new scenes of every held-out transfer set,
stays within 20 points of what was measured when the network was shipped (docs/results.md,
"Transfer benchmark"), and so does the best ``sim_*`` network beside them. ``real_pegg_d``
scored 2.1 % on these scenes (0.8 % on the benchmark's): it has no bound that could fail and is
left out (docs/results.md says why)."""

from __future__ import annotations

import pytest

from pegg.transfer.benchmark import run_benchmark, summarise
from pegg.transfer.scoring import NetworkEntry
from pegg.transfer.sets import ensure_set

pytestmark = pytest.mark.slow

HELD_OUT = ("transfer_sensor", "transfer_distance", "transfer_table", "transfer_objects")
SCENES, SEED = 12, 101  # not the benchmark's seed 20: scenes no number was tuned on
MEASURED = {  # top-1 plausible, metric path, mean of the held-out sets (seed 101, 12 scenes)
    "real_grconvnet_rgbd": 0.396,
    "real_ggcnn2_rgbd": 0.375,
    "real_pegg_rgbd": 0.354,
    "sim_pegg_rgbd": 0.625,  # the best network on the benchmark, beside them
}


@pytest.fixture(scope="module")
def scores(tmp_path_factory):
    data = tmp_path_factory.mktemp("transfer_sets")
    sets = [ensure_set(name, data, SCENES, SEED, progress=False) for name in HELD_OUT]
    networks = [NetworkEntry(name, f"pretrained:{name}") for name in MEASURED]
    summaries = summarise(run_benchmark(sets, networks, oracle=False, progress=False))
    means = {}
    for name in MEASURED:
        rows = [s for s in summaries if s.network == name and s.path == "metric"]
        assert len(rows) == len(HELD_OUT)
        means[name] = sum(r.top1_plausible for r in rows) / len(rows)
    return means


@pytest.mark.parametrize("name", sorted(MEASURED))
def test_a_real_network_keeps_its_transfer_score_on_fresh_scenes(scores, name):
    assert scores[name] >= MEASURED[name] - 0.20, f"{name}: {scores[name]:.3f}"
