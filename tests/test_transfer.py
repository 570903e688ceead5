"""The transfer benchmark (``pegg-transfer``): the frame scores on hand-made frames, the command
on two tiny scenes per set with one shipped network (every row present, rates in [0, 1], one
row recomputed directly), fresh run folders and reused sets."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from pegg.camera import PinholeCamera
from pegg.cli.transfer import main
from pegg.data.jacquard import jacquard_label_files
from pegg.data.scenes import SceneFrame, SceneTruth
from pegg.geometry import Grasps, grasps_to_rectangles
from pegg.inference import GraspPredictor
from pegg.plausibility import plausible_grasps
from pegg.transfer import SETS, Summary, ensure_set, summary_table
from pegg.transfer.scoring import score_frame
from pegg.transfer.sets import SetError, set_arguments, set_folder

NETWORK = "sim_ggcnn2_rgbd"  # the fastest shipped network
SCENES = 2


def _frame(rects: np.ndarray) -> SceneFrame:
    """A 64 px frame at 0.5 m (fx 400 px: 1.25 mm per pixel) with one 12 x 12 px box object
    30 mm tall."""
    mask = np.zeros((64, 64), bool)
    mask[26:38, 26:38] = True
    depth = np.where(mask, 0.47, 0.5).astype(np.float32)
    camera = PinholeCamera(64, 64, 400.0, 400.0, 31.5, 31.5)
    rgb = np.zeros((64, 64, 3), np.uint8)
    return SceneFrame("0_scene000000", rgb, depth, camera, rects, SceneTruth(mask, depth, 400.0))


def _grasps(rows: list[tuple[float, float, float, float]]) -> Grasps:
    """Grasps of (row, col, angle rad, opening px), jaw = opening / 2."""
    a = np.array(rows, dtype=np.float64).reshape(-1, 4)
    return Grasps(a[:, :2], a[:, 2], a[:, 3], a[:, 3] / 2)


def test_a_frame_scores_its_best_grasp_and_its_top_five():
    across = (32.0, 32.0, 0.0, 20.0)  # 25 mm, jaw ends at cols 22 and 42: off the box
    label = grasps_to_rectangles(np.array([[32.0, 32.0]]), np.zeros(1), np.array([20.0]), [10.0])
    frame = _frame(label)
    score = score_frame(frame, _grasps([across, (5.0, 5.0, 0.0, 20.0), across]))
    assert (score.grasps, score.top1_plausible, score.correct) == (3, True, True)
    assert score.top5_plausible_share == pytest.approx(2 / 5)  # two missing slots count as no
    short = score_frame(frame, _grasps([(32.0, 32.0, 0.0, 8.0)]))  # jaw ends inside the box
    assert (short.top1_plausible, short.top5_plausible_share, short.correct) == (False, 0.0, False)
    rotated = score_frame(frame, _grasps([(32.0, 32.0, math.pi / 2, 20.0)]))
    assert (rotated.top1_plausible, rotated.correct) == (True, False)  # 90 degrees off the label


def test_a_frame_without_grasps_scores_zero():
    score = score_frame(_frame(np.zeros((0, 4, 2))), _grasps([]))
    assert (score.grasps, score.top1_plausible, score.top5_plausible_share) == (0, False, 0.0)
    assert score.correct is None  # no labels: no rectangle metric


def test_the_held_out_mean_leaves_out_the_in_distribution_set():
    rows = [
        Summary("realistic", "net", "metric", 10, 1.0, 1.0, 1.0),
        Summary("transfer_sensor", "net", "metric", 10, 0.2, 0.1, math.nan),
        Summary("transfer_table", "net", "metric", 10, 0.4, 0.3, 0.5),
    ]
    line = summary_table(rows).splitlines()[2]
    assert line == (
        "| net | metric | 100.0 / 100.0 / 100.0 | 20.0 / 10.0 / — | 40.0 / 30.0 / 50.0 "
        "| 30.0 / 20.0 / 50.0 |"
    )


def test_a_folder_holding_another_set_is_refused(tmp_path):
    arguments = set_arguments("realistic", SCENES, 20)
    root = set_folder(tmp_path, arguments, "realistic")
    root.mkdir(parents=True)
    manifest = {"generator": "pegg-synth", "complete": True, "scenes": 99}
    (root / "pegg_synth.json").write_text(json.dumps(manifest))
    (root / "camera.json").write_text("{}")
    with pytest.raises(SetError, match="other settings"):
        ensure_set("realistic", tmp_path, SCENES, 20)


@pytest.fixture(scope="module")
def benchmark(tmp_path_factory):
    """Two runs of the command into one ``--out``: every set, then ``realistic`` alone with the
    same network given again as a checkpoint."""
    base = tmp_path_factory.mktemp("transfer")
    common = ["--scenes", str(SCENES), "--size", "192", "--networks", NETWORK, "--quiet"]
    common += ["--workers", "1"]
    common += ["--data-dir", str(base / "data"), "--out", str(base / "runs")]
    assert main(common) == 0
    first = sorted((base / "runs").iterdir())
    again = ["--sets", "realistic", "--no-oracle", "--ckpt", f"pretrained:{NETWORK}"]
    assert main([*common, *again]) == 0
    return base, first[0], sorted((base / "runs").iterdir())


def _read(path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


def test_the_table_has_every_set_network_and_path_with_rates_in_0_1(benchmark):
    _, run, _ = benchmark
    summary = _read(run / "summary.csv")
    rows = {(r["set"], r["network"], r["path"]) for r in summary}
    expected = {(s, NETWORK, p) for s in SETS for p in ("metric", "metric_unchecked", "crop")}
    assert rows == expected | {(s, "oracle", "masks") for s in SETS}
    for r in summary:
        assert int(r["frames"]) == SCENES
        for key in ("top1_plausible", "top5_plausible_share", "rectangle"):
            assert 0.0 <= float(r[key]) <= 1.0
    table = (run / "results.md").read_text()
    assert f"| {NETWORK} | metric |" in table and f"| {NETWORK} | crop |" in table
    assert "| oracle | masks |" in table
    assert (run / "results.png").read_bytes()[:4] == b"\x89PNG"
    assert f"| {NETWORK} | metric_unchecked |" in table
    assert len(_read(run / "results.csv")) == len(SETS) * SCENES * 4  # 3 paths and the oracle


def _direct_scores(
    predictor: GraspPredictor, root, jaws: bool = True
) -> dict[str, tuple[bool, float]]:
    """Per scene of a set: the best grasp plausible and the top-5 plausible share, computed from
    the files and the predictor alone (not through pegg.transfer), with or without the jaw
    and executability checks, judged with the plausibility's depth rules."""
    camera = json.loads((root / "camera.json").read_text())
    scores = {}
    for label, scene in zip(jacquard_label_files(root), camera["scenes"], strict=True):
        prefix = str(label)[: -len("_grasps.txt")]
        rgb = cv2.cvtColor(cv2.imread(f"{prefix}_RGB.png"), cv2.COLOR_BGR2RGB)
        depth = cv2.imread(f"{prefix}_stereo_depth.tiff", cv2.IMREAD_UNCHANGED)
        truth = cv2.imread(f"{prefix}_perfect_depth.tiff", cv2.IMREAD_UNCHANGED)
        mask = cv2.imread(f"{prefix}_mask.png", cv2.IMREAD_GRAYSCALE) > 0
        side, fx = camera["width"], scene["fx"]
        intrinsics = PinholeCamera(side, side, fx, fx, camera["cx"], camera["cy"])
        found = predictor.predict(
            rgb, depth, k=5, intrinsics=intrinsics, jaws=jaws, checks=jaws
        ).grasps
        n = len(found)
        centres, angles, openings = np.zeros((1, 5, 2)), np.zeros((1, 5)), np.zeros((1, 5))
        centres[0, :n], angles[0, :n], openings[0, :n] = found.centres, found.angles, found.openings
        valid = np.arange(5)[None] < n
        plausible = plausible_grasps(
            centres, angles, openings, valid, mask[None], truth[None], fx, cameras=[intrinsics]
        )
        scores[Path(prefix).name] = (bool(plausible[0, 0]), float(plausible[0].mean()))
    return scores


@pytest.mark.parametrize("path", ["metric", "metric_unchecked"])
def test_the_rows_match_a_direct_computation(benchmark, path):
    base, run, _ = benchmark
    predictor = GraspPredictor(f"pretrained:{NETWORK}")
    recorded = [r for r in _read(run / "results.csv") if r["path"] == path]
    shares = []
    for name in SETS:
        root = next((base / "data").glob(f"{name}_*"))
        direct = _direct_scores(predictor, root, jaws=path == "metric")
        rows = {r["scene"]: r for r in recorded if r["set"] == name}
        assert rows.keys() == direct.keys()
        for scene, (top1, share) in direct.items():
            assert rows[scene]["top1_plausible"] == str(top1)
            assert float(rows[scene]["top5_plausible_share"]) == pytest.approx(share)
            shares.append(share)
        summary = next(
            r
            for r in _read(run / "summary.csv")
            if (r["set"], r["network"], r["path"]) == (name, NETWORK, path)
        )
        mean = np.mean([direct[s][1] for s in direct])
        assert float(summary["top5_plausible_share"]) == pytest.approx(mean)
    assert max(shares) > 0  # the comparison is not between zeros only


def test_a_second_run_writes_a_fresh_folder_and_reuses_the_sets(benchmark):
    _, first, runs = benchmark
    assert len(runs) == 2 and runs[0] == first
    assert {r["set"] for r in _read(first / "summary.csv")} == set(SETS)  # not overwritten
    second = json.loads((runs[1] / "run.json").read_text())
    assert second["sets"]["realistic"]["generated"] is False
    assert json.loads((first / "run.json").read_text())["sets"]["realistic"]["generated"]
    rows = _read(runs[1] / "summary.csv")
    assert {(r["set"], r["network"]) for r in rows} == {
        ("realistic", NETWORK),
        ("realistic", f"pretrained:{NETWORK}"),
    }
    same = {r["network"]: r["top1_plausible"] for r in rows if r["path"] == "metric"}
    assert same[NETWORK] == same[f"pretrained:{NETWORK}"]  # a checkpoint row scores alike


def test_a_refused_set_is_one_line_and_claims_no_run_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)  # the one-line report, as users see it
    root = set_folder(tmp_path / "data", set_arguments("realistic", 1, 20), "realistic")
    root.mkdir(parents=True)
    (root / "notes.txt").write_text("someone else's")
    argv = ["--scenes", "1", "--sets", "realistic", "--networks", NETWORK, "--quiet"]
    with pytest.raises(SystemExit) as stopped:
        main([*argv, "--data-dir", str(tmp_path / "data"), "--out", str(tmp_path / "runs")])
    assert stopped.value.code == 2
    assert capsys.readouterr().err == (
        f"pegg: transfer benchmark: {root} exists and holds no pegg-synth set; give another "
        "--data-dir\n"
    )
    assert not (tmp_path / "runs").exists()
