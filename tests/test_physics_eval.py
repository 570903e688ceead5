"""Specification of physics-checked scoring (``pegg.sim.physics``, ``eval.py physics=true``) and of
the shipped PEGG-Net's accuracy on freshly generated scenes."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch
from training_fixtures import compose_cfg

from pegg.data.jacquard import JacquardDataset
from pegg.data.synthetic import PRESETS, Views, generate_dataset
from pegg.encoding import postprocess
from pegg.geometry import Grasps
from pegg.sim.physics import PhysicsChecker
from pegg.training.checkpoint import load_module

SIM_SIZE = 256  # the sim recipes' image side (conf/data/synthetic_sim.yaml)
SIM_VIEWS = Views(heights_m=(0.25, 0.55), max_tilt_deg=10.0)


def _sim_like(root, scenes: int, seed: int):
    generate_dataset(
        "jacquard",
        root,
        scenes,
        seed=seed,
        size=SIM_SIZE,
        objects=(1, 4),
        views=SIM_VIEWS,
        progress=False,
    )
    return root


@pytest.fixture(scope="module")
def fresh_root(tmp_path_factory):
    """Scenes the shipped networks never saw: the training set's settings, another seed."""
    return _sim_like(tmp_path_factory.mktemp("fresh"), scenes=20, seed=12345)


@pytest.fixture(scope="module")
def real_fresh_root(tmp_path_factory):
    """Realistic scenes the real_* networks never saw: ``make data-real``'s settings (the
    ``realistic`` preset at 256 px), another seed."""
    settings = {**PRESETS["realistic"], "size": SIM_SIZE}
    root = tmp_path_factory.mktemp("real_fresh")
    generate_dataset(out=root, scenes=20, seed=12345, progress=False, **settings)
    return root


def _label_grasp(checker: PhysicsChecker, index: int) -> Grasps:
    """The first labelled grasp of sample ``index`` in network-input pixels."""
    first = checker.labels[index].read_text().splitlines()[0]
    x, y, theta, opening, jaw = (float(v) for v in first.split(";"))  # Jacquard's x;y;theta;w;h
    s = checker.input_size / checker.size
    return Grasps(
        np.array([[y * s, x * s]]),
        np.radians([-theta]),
        np.array([opening * s]),
        np.array([jaw * s]),
    )


def test_labelled_grasps_lift_and_grasps_on_bare_table_do_not(fresh_root):
    checker = PhysicsChecker(fresh_root, input_size=128)
    lifted = [checker(i, _label_grasp(checker, i)) for i in range(4)]
    corner = Grasps(np.array([[4.0, 4.0]]), np.zeros(1), np.array([20.0]), np.array([10.0]))
    assert sum(lifted) >= 2, lifted  # the labeller's grasps mostly hold in physics
    assert not checker(0, corner)


def test_a_folder_without_a_generator_manifest_is_refused(tmp_path):
    with pytest.raises(ValueError, match="pegg_synth.json"):
        PhysicsChecker(tmp_path, input_size=128)


# Measured on these 20 scenes (the held-out 240 of the training set in brackets, from the
# sidecars): PEGG-Net RGB-D 90 % (92.5 %), PEGG-Net D 60 % (60.0 %), GG-CNN2 90 % (85.4 %),
# GR-ConvNet 85 % (91.2 %), each read as it was trained (stereo holes at zero). The real_*
# networks (3,000 steps, holes filled) on 20 fresh realistic scenes (real_fresh_root; the 150
# held-out realistic scenes in brackets): PEGG-Net RGB-D 85 % (86.0 %), PEGG-Net D 75 % (66.7 %),
# GG-CNN2 70 % (82.7 %), GR-ConvNet 90 % (92.7 %). Each bound is 20 points (4 scenes) below: it
# tells a working network from a broken, stale or untrained one, not one scene from another.
SHIPPED_BOUNDS = {
    "sim_pegg_rgbd": 0.70,
    "sim_pegg_d": 0.40,
    "sim_ggcnn2_rgbd": 0.70,
    "sim_grconvnet_rgbd": 0.65,
    "real_pegg_rgbd": 0.65,
    "real_pegg_d": 0.55,
    "real_ggcnn2_rgbd": 0.50,
    "real_grconvnet_rgbd": 0.70,
}


def test_every_shipped_network_has_an_accuracy_bound():
    from pegg.models.shipped import available_pretrained

    assert set(SHIPPED_BOUNDS) == set(available_pretrained())


@pytest.mark.parametrize("name", sorted(SHIPPED_BOUNDS))
def test_shipped_networks_score_well_on_fresh_scenes(request, name):
    """sim_* on fresh approach-view scenes, real_* on fresh realistic ones (sensor depth)."""
    root = request.getfixturevalue("real_fresh_root" if name.startswith("real_") else "fresh_root")
    module = load_module(f"pretrained:{name}").eval()
    hp = module.hparams
    holes = module.training_holes  # as the network was trained (its card, pegg.data.holes)
    dataset = JacquardDataset(root, hp.input_size, hp.modality, depth="stereo", holes=holes)
    metric = module.make_metric()
    with torch.inference_mode():
        for start in range(0, len(dataset), 10):
            items = [dataset[i] for i in range(start, min(start + 10, len(dataset)))]
            x = torch.stack([item["x"] for item in items])
            metric.update(*postprocess(*module(x)), [item["rects"] for item in items])
    assert len(dataset) == 20
    assert float(metric.compute()) >= SHIPPED_BOUNDS[name]


def _fresh_eval_cfg(fresh_root, out, *extra):
    """eval.py's config scoring the shipped PEGG-Net on the 4 held-out scenes of ``fresh_root``
    with physics=true, writing into ``out``."""
    return compose_cfg(
        "eval",
        [
            "ckpt_path=pretrained:sim_pegg_rgbd",
            "data=synthetic_sim",
            f"data.root={fresh_root}",
            "data.scenes=20",
            "data.scene_seed=12345",
            "data.train_fraction=0.8",  # 4 held-out scenes
            "data.num_workers=0",
            f"paths.output_dir={out}",
            "physics=true",
            *extra,
        ],
    )


@pytest.mark.slow
def test_eval_with_physics_executes_each_best_grasp(fresh_root, tmp_path):
    from pegg.evaluation import evaluate

    out = tmp_path / "eval"
    cfg = _fresh_eval_cfg(fresh_root, out, "num_pictures=1", "physics_labels=true")
    summary = evaluate(cfg, PhysicsChecker)  # what eval.py physics=true does
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == summary["images"] == 4 and "lifted" in rows[0]
    lifted = sum(r["lifted"] == "True" for r in rows)
    assert summary["lifted"] == lifted and summary["lift_rate"] == pytest.approx(lifted / 4)
    label_lifted = sum(r["label_lifted"] == "True" for r in rows)
    assert summary["label_lifted"] == label_lifted >= 2  # the labels mostly hold (28/30 measured)
    # each row's verdict is the physics of that row's grasp (pybullet is deterministic here)
    checker = PhysicsChecker(fresh_root, input_size=128)
    for r in rows:
        grasp = Grasps(
            np.array([[float(r["row"]), float(r["col"])]]),
            np.radians([float(r["angle_deg"])]),
            np.array([float(r["opening_px"])]),
            np.array([float(r["jaw_px"])]),
        )
        assert checker(r["image"], grasp) == (r["lifted"] == "True"), r


def test_the_reference_label_is_one_of_the_image_labels_and_the_same_every_run():
    from pegg.evaluation import label_grasp
    from pegg.geometry import grasps_to_rectangles

    centres = np.array([[10.0, 20.0], [40.0, 50.0], [70.0, 30.0]])
    angles, openings, jaws = (
        np.array([0.3, -1.0, 1.2]),
        np.array([20.0, 30.0, 25.0]),
        np.full(3, 8.0),
    )
    rects = torch.as_tensor(grasps_to_rectangles(centres, angles, openings, jaws))
    picks = []
    for index in range(12):
        grasp = label_grasp(rects, index)
        again = label_grasp(rects, index)
        assert np.allclose(grasp.centres, again.centres)
        k = int(np.argmin(np.linalg.norm(centres - np.asarray(grasp.centres)[0], axis=1)))
        assert np.allclose(np.asarray(grasp.centres)[0], centres[k])
        assert np.isclose(float(np.asarray(grasp.angles)[0]), angles[k])
        assert np.isclose(float(np.asarray(grasp.openings)[0]), openings[k])
        picks.append(k)
    assert len(set(picks)) > 1  # drawn, not always the first label
    with pytest.raises(ValueError, match="image 3 has no labelled grasp"):
        label_grasp(torch.zeros(0, 4, 2), 3)


def test_physics_labels_without_physics_is_a_config_error(fresh_root, tmp_path):
    from pegg.evaluation import evaluate
    from pegg.training.checks import ConfigError

    cfg = compose_cfg(
        "eval",
        [
            "ckpt_path=pretrained:sim_pegg_rgbd",
            "data=synthetic_sim",
            f"data.root={fresh_root}",
            f"paths.output_dir={tmp_path / 'eval'}",
            "physics_labels=true",
        ],
    )
    with pytest.raises(ConfigError, match="physics_labels=true .* needs physics=true"):
        evaluate(cfg, None)


def test_physics_checks_each_held_out_image_by_its_file_not_its_position(fresh_root, tmp_path):
    """The held-out split's position ``i`` is not the folder's ``i``-th scene: the check must be
    handed each image's own label file (a position would rebuild a training scene)."""
    from pegg.evaluation import evaluate

    seen = []

    def physics(root, input_size):
        def check(label, grasp):
            seen.append(label)
            return True

        return check

    out = tmp_path / "eval"
    cfg = _fresh_eval_cfg(fresh_root, out, "num_pictures=0")
    summary = evaluate(cfg, physics)
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert summary["lifted"] == len(rows) == 4
    assert [p.name for p in seen] == [f"{r['image']}_grasps.txt" for r in rows]
    checker = PhysicsChecker(fresh_root, input_size=128)
    held_out = [checker.scene_of(p) for p in seen]
    assert [checker.scene_of(int(r["index"])) for r in rows] != held_out  # positions differ
    dataset = JacquardDataset(fresh_root, 128, "rgbd", depth="stereo")
    names = {s.name for s in dataset.samples}
    assert {r["image"] for r in rows} <= names
