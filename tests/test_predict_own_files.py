"""Specification of ``pegg-predict`` on a real user's files: explicit colour/depth pairs, the
metric-scale path with intrinsics, region and mask, the picture, why fewer grasps came back,
bad input (one line, nothing written, status 2) and output folders on other filesystems."""

from __future__ import annotations

import csv
import json
import os
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from test_export import write_checkpoint

from pegg.cli.export import main as export_main
from pegg.cli.predict import main

H, W = 120, 160
K = {"fx": 100.0, "fy": 100.0, "cx": 79.5, "cy": 59.5, "width": W, "height": H}
# A random network finds peaks anywhere, most on the bare table: the jaw check and the
# executability checks would drop those (tested on their own below and in
# test_executability.py), so the other tests keep the network's grasps.
ARGS = [
    "--threshold", "-100", "--min-distance", "5", "--quiet", "--scale", "0.005", "--no-jaw-check",
    "--no-checks",
]  # fmt: skip


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "tiny.ckpt"
    # seed 0: the same weights whatever ran before (some give no interior peak)
    write_checkpoint(path, name="ggcnn2", modality="rgbd", size=32, seed=0)
    return path


@pytest.fixture
def one_line(monkeypatch):
    """Errors as the user sees them: one line, not the traceback the test suite asks for."""
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)


def write_dump(folder: Path, colour: str = "color.png", depth: str = "depth.png") -> Path:
    """A RealSense-style dump: colour PNG, 16-bit millimetre depth PNG, intrinsics JSON."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    rgb = cv2.GaussianBlur(rng.integers(0, 256, (H, W, 3), dtype=np.uint8), (0, 0), 2)
    rr, cc = np.mgrid[0:H, 0:W]
    metres = 0.6 - 0.05 * np.exp(-((rr - 60) ** 2 + (cc - 90) ** 2) / 100)
    cv2.imwrite(str(folder / colour), rgb)
    cv2.imwrite(str(folder / depth), np.round(metres * 1000).astype(np.uint16))
    (folder / "intrinsics.json").write_text(json.dumps(K))
    return folder


def run(model, *argv, extra=ARGS):
    return main([str(model), *map(str, argv), *extra])


def metric_args(folder: Path) -> list:
    return ["--depth-scale", 0.001, "--intrinsics", folder / "intrinsics.json"]


def test_a_realsense_dump_pairs_color_png_with_depth_png_named_after_its_folder(model, tmp_path):
    dump = write_dump(tmp_path / "scene7")
    assert run(model, dump, *metric_args(dump), "--out", tmp_path / "o") == 0
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [
        "grasps.csv",
        "scene7.json",
        "scene7.png",
    ]
    record = json.loads((tmp_path / "o" / "scene7.json").read_text())
    assert record["rgb"].endswith("color.png") and record["depth"].endswith("depth.png")


def test_tagged_names_and_explicit_depth_files_pair_the_same_frame(model, tmp_path):
    write_dump(tmp_path / "a", "shot_Color.png", "shot_Depth.png")
    assert (
        run(
            model,
            tmp_path / "a" / "shot_Color.png",
            *metric_args(tmp_path / "a"),
            "--out",
            tmp_path / "tagged",
        )
        == 0
    )
    write_dump(tmp_path / "b", "left.png", "range.png")
    argv = [tmp_path / "b" / "left.png", "--depth", tmp_path / "b" / "range.png"]
    assert run(model, *argv, *metric_args(tmp_path / "b"), "--out", tmp_path / "explicit") == 0
    tagged = json.loads((tmp_path / "tagged" / "shot.json").read_text())["grasps"]
    explicit = json.loads((tmp_path / "explicit" / "left.json").read_text())["grasps"]
    assert tagged == explicit and len(tagged) == 5


def test_intrinsics_give_metric_grasps_in_the_csv_and_a_picture_with_tiles(model, tmp_path):
    dump = write_dump(tmp_path / "d")
    assert (
        run(model, dump, *metric_args(dump), "--roi", "40,20,100,80", "--out", tmp_path / "o") == 0
    )
    with open(tmp_path / "o" / "grasps.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 5
    for r in rows:
        col, row = float(r["col"]), float(r["row"])
        assert 40 <= round(col) < 140 and 20 <= round(row) < 100  # inside the roi
        z = float(r["z_m"])
        assert 0.549 < z < 0.601
        assert float(r["x_m"]) == pytest.approx((col - 79.5) * z / 100, abs=1e-6)
        assert float(r["opening_m"]) == pytest.approx(float(r["opening_px"]) * z / 100, rel=1e-5)
    record = json.loads((tmp_path / "o" / "d.json").read_text())
    assert record["metric"]["input_m_per_px"] == 0.005
    assert record["metric"]["plane"]["distance_m"] == pytest.approx(0.6, abs=0.002)
    assert record["metric"]["factor"] == pytest.approx(0.6 / 100 / 0.005, rel=1e-3)
    picture = cv2.imread(str(tmp_path / "o" / "d.png"))[..., ::-1]
    assert picture.shape[0] == H and picture.shape[1] > W  # the frame and its legend
    blue = np.all(picture[:H, :W] == (80, 170, 255), axis=2)  # tile outlines
    green = np.all(picture[:H, :W] == (0, 230, 120), axis=2)  # the roi's outline
    assert blue.sum() > 50 and green[20:100, 40].mean() > 0.5


def test_a_workspace_mask_limits_the_search(model, tmp_path):
    dump = write_dump(tmp_path / "d")
    mask = np.zeros((H, W), np.uint8)
    mask[30:70, 60:120] = 255
    cv2.imwrite(str(tmp_path / "mask.png"), mask)
    argv = [dump, *metric_args(dump), "--workspace-mask", tmp_path / "mask.png"]
    assert run(model, *argv, "--out", tmp_path / "o") == 0
    for g in json.loads((tmp_path / "o" / "d.json").read_text())["grasps"]:
        assert mask[round(g["row"]), round(g["col"])]


def test_fewer_grasps_than_top_k_says_which_filter_removed_how_many(model, tmp_path, capsys):
    dump = write_dump(tmp_path / "d")
    extra = ["--quiet", "--scale", "0.005", "--min-distance", "5", "--threshold", "0.99"]
    assert run(model, dump, *metric_args(dump), "--out", tmp_path / "o", extra=extra) == 0
    err = capsys.readouterr().err
    (line,) = [x for x in err.splitlines() if "of --top-k" in x]
    assert line.startswith("pegg: note: d: 0 of --top-k 5 grasp(s): the quality maps had ")
    assert "at or below --threshold 0.99" in line


@pytest.fixture(scope="module")
def model_on_boxes(tmp_path_factory):
    """A random network some of whose peaks fall on the boxes below (seed 3; with the padded
    tile grid, seed 0's all fall on the table)."""
    path = tmp_path_factory.mktemp("model") / "tiny3.ckpt"
    write_checkpoint(path, name="ggcnn2", modality="rgbd", size=32, seed=3)
    return path


def test_the_jaw_check_keeps_grasps_on_the_object_with_both_fingers_beside_it(
    model_on_boxes, tmp_path
):
    model = model_on_boxes
    # a grid of 30 mm boxes of 8 x 8 px (46 mm at their tops, 0.57 m) 20 px apart on the table
    # at 0.6 m: by default (the jaw check on) every grasp is centred on a box, both jaw ends lie
    # off every box and the opening fits the gripper; the random network's own grasps do not
    dump = write_dump(tmp_path / "d")
    metres = np.full((H, W), 0.6)
    for top in range(16, H - 16, 20):
        for left in range(16, W - 16, 20):
            metres[top : top + 8, left : left + 8] = 0.57
    cv2.imwrite(str(dump / "depth.png"), np.round(metres * 1000).astype(np.uint16))
    on_box = metres < 0.59

    def grasps(out: str, extra: list) -> list[dict]:
        assert run(model, dump, *metric_args(dump), "--out", tmp_path / out, extra=extra) == 0
        return json.loads((tmp_path / out / "d.json").read_text())["grasps"]

    def fits(g: dict) -> bool:
        row, col, half = g["row"], g["col"], g["opening_px"] / 2
        axis = np.array([-np.sin(g["angle_rad"]), np.cos(g["angle_rad"])])
        ends = [np.array([row, col]) + s * half * axis for s in (1, -1)]
        off = [
            not (0 <= round(r) < H and 0 <= round(c) < W and on_box[round(r), round(c)])
            for r, c in ends
        ]
        return bool(on_box[round(row), round(col)] and all(off) and g["opening_m"] <= 0.085)

    checked = grasps("checked", [a for a in ARGS if a != "--no-jaw-check"])
    assert len(checked) == 5 and all(fits(g) for g in checked)
    assert not all(fits(g) for g in grasps("unchecked", ARGS))


def test_without_intrinsics_one_warning_line_says_what_is_lost(model, tmp_path, capsys):
    dump = write_dump(tmp_path / "d")
    # --sanity off: the dump's colour is noise unrelated to its depth (the alignment rule's)
    assert run(model, dump, "--depth-scale", 0.001, "--sanity", "off", "--out", tmp_path / "o") == 0
    (warning,) = [x for x in capsys.readouterr().err.splitlines() if "warning" in x]
    assert warning.startswith("pegg: warning: no intrinsics:")
    assert "openings are in pixels only (give --intrinsics" in warning


BAD = [
    ("fx_zero", "intrinsics error", "fx 0, fy 100: focal lengths must be > 0"),
    ("fx_negative", "intrinsics error", "fx -50, fy 100: focal lengths must be > 0"),
    ("centre_outside", "intrinsics error", "principal point (cx 400, cy 59.5) lies outside"),
    ("depth_scale_far", "input error", "median depth 600 with --depth-scale 1 is not plausible"),
    ("plane_far", "depth scale error", "the working plane lies 6 m from the camera"),
    (
        "roi_outside",
        "region error",
        "roi (150, 10, 40, 40): (x, y, w, h) must lie inside the 160x120",
    ),
    (
        "mask_size",
        "region error",
        "workspace mask of shape (60, 80): expected the frame's (120, 160)",
    ),
    ("depth_size", "frame size error", "depth is 160x100 but left.png is 160x120"),
    ("min_distance", "input error", "--min-distance -3: expected input pixels >= 0"),
    ("no_scale", "input error", "records no training scale (metres per input pixel)"),
    ("threshold_nan", "input error", "--threshold nan: expected a finite quality"),
    ("threads_zero", "input error", "--threads 0: expected at least 1"),
]


@pytest.mark.parametrize(("case", "kind", "message"), BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_one_line_and_nothing_is_written(
    model, tmp_path, capsys, one_line, case, kind, message
):
    dump = write_dump(tmp_path / "d", "left.png", "range.png")
    intrinsics = dict(K)
    argv: list = [dump / "left.png", "--depth", dump / "range.png", *metric_args(dump)]
    extra = list(ARGS)
    if case == "fx_zero":
        intrinsics["fx"] = 0
    elif case == "fx_negative":
        intrinsics["fx"] = -50
    elif case == "centre_outside":
        intrinsics["cx"] = 400
    elif case == "depth_scale_far":
        argv[argv.index(0.001)] = 1
    elif case == "plane_far":
        argv[argv.index(0.001)] = 0.01
    elif case == "roi_outside":
        argv += ["--roi", "150,10,40,40"]
    elif case == "mask_size":
        cv2.imwrite(str(tmp_path / "mask.png"), np.full((60, 80), 255, np.uint8))
        argv += ["--workspace-mask", tmp_path / "mask.png"]
    elif case == "depth_size":
        depth = cv2.imread(str(dump / "range.png"), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(dump / "range.png"), depth[:100])
    elif case == "min_distance":
        extra[extra.index("5")] = "-3"
    elif case == "no_scale":
        at = extra.index("--scale")
        extra = extra[:at] + extra[at + 2 :]
    elif case == "threshold_nan":
        extra[extra.index("-100")] = "nan"
    elif case == "threads_zero":
        extra += ["--threads", "0"]
    (dump / "intrinsics.json").write_text(json.dumps(intrinsics))
    with pytest.raises(SystemExit) as code:
        run(model, *argv, "--out", tmp_path / "out", extra=extra)
    assert code.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"pegg: {kind}: ") and message in err, err
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA device")
def test_a_cuda_device_without_one_is_one_line(model, tmp_path, capsys, one_line):
    dump = write_dump(tmp_path / "d")
    with pytest.raises(SystemExit) as code:
        run(model, dump, "--device", "cuda", "--out", tmp_path / "out")
    assert code.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pegg: input error: --device cuda: CUDA is not available here ("), err
    assert err.endswith("; use --device cpu"), err
    assert not (tmp_path / "out").exists()


def test_out_on_another_filesystem_or_a_link_to_one_is_written(model, tmp_path, tmpfs):
    assert os.stat(tmpfs).st_dev != os.stat(tmp_path).st_dev
    dump = write_dump(tmp_path / "d")
    for out in (tmpfs, tmpfs / "new" / "deeper"):  # the mount point itself; a folder inside
        assert run(model, dump, *metric_args(dump), "--out", out, "--force") == 0
        assert (out / "d.json").is_file() and (out / "grasps.csv").is_file()
    (tmpfs / "target").mkdir()
    (tmp_path / "link").symlink_to(tmpfs / "target")
    (tmp_path / "dangling").symlink_to(tmpfs / "not_yet")
    for link in (tmp_path / "link", tmp_path / "dangling"):
        assert run(model, dump, *metric_args(dump), "--out", link) == 0
        assert (link / "d.png").is_file()
    assert not [p for p in tmpfs.rglob(".*")] and not [p for p in tmp_path.glob(".*")]


def test_a_read_only_out_is_one_line_for_predict_and_export(
    model, tmp_path, tmpfs, capsys, one_line
):
    if subprocess.run(["mount", "-o", "remount,ro", str(tmpfs)]).returncode != 0:
        pytest.skip("cannot remount the tmpfs read-only")
    dump = write_dump(tmp_path / "d")
    for command in (
        lambda: run(model, dump, *metric_args(dump), "--out", tmpfs / "o"),
        lambda: export_main([str(model), "--out", str(tmpfs / "e")]),
    ):
        with pytest.raises(SystemExit) as code:
            command()
        assert code.value.code == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "is on a read-only file system" in err, err


def test_the_census_counts_each_filter_on_a_hand_made_quality_map():
    from pegg.inference.metric.shortfall import border_share, peak_census, shortfall_line

    q = np.zeros((1, 128, 128), np.float32)
    q[0, 64, 64] = 0.9  # kept
    q[0, 10, 64] = 0.8  # within 20 px of the border
    q[0, 64, 100] = 0.1  # below the threshold
    census = peak_census(q, min_distance=20, threshold=0.2)
    assert census == {"peaks": 3, "below_threshold": 1, "border": 1, "detected": 1}
    assert border_share(128, 20) == pytest.approx(0.3125)  # 31 % of each side
    settings = {"threshold": "0.2", "min_distance": "20 px", "max_opening": "", "duplicates": ""}
    line = shortfall_line("a", 1, 5, census, settings)
    assert line == (
        "a: 1 of --top-k 5 grasp(s): the quality maps had 3 peak(s); 1 at or below --threshold "
        "0.2; 1 within the border band (20 px)"
    )
    assert shortfall_line("a", 5, 5, census, settings) is None
    jaws = shortfall_line("a", 0, 5, census | {"jaws_not_raised": 2, "jaws_blocked": 3}, settings)
    assert jaws is not None and jaws.endswith(
        "; 2 centred where the depth rises nothing off the plane; 3 with no room for a finger "
        "beside the object within the gripper's reach (--no-jaw-check keeps the network's "
        "openings)"
    )
