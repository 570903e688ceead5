"""Specification of ``pegg-predict``: the user's own RGB-D images in, grasps as JSON, CSV and
pictures out."""

import csv
import json
import math

import cv2
import numpy as np
import pytest
from test_export import write_checkpoint

from pegg.cli.predict import main
from pegg.inference import GraspPredictor
from pegg.inference.files.frames import read_frame, read_intrinsics
from pegg.inference.files.images import ImagePair, fill_depth_holes

pytestmark = pytest.mark.runtimes  # OpenVINO / ONNX Runtime: a pytest process of their own

H, W = 120, 160
K = {"fx": 100.0, "fy": 100.0, "cx": 79.5, "cy": 59.5, "width": W, "height": H}
# random weights give flat maps: accept every peak, a few pixels apart
ARGS = ["--threshold", "-100", "--min-distance", "5", "--quiet"]


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "tiny.ckpt"
    write_checkpoint(path, name="ggcnn2", modality="rgbd", size=96)
    return path


def scene(seed=0):
    """A colour image and a smooth depth (metres, 0.45-0.6 m) with a few holes."""
    rng = np.random.default_rng(seed)
    rgb = cv2.GaussianBlur(rng.integers(0, 256, (H, W, 3), dtype=np.uint8), (0, 0), 2)
    rr, cc = np.mgrid[0:H, 0:W]
    depth = (0.6 - 0.15 * np.exp(-((rr - 60) ** 2 + (cc - 90) ** 2) / 600)).astype(np.float32)
    depth[5:8, 10:14] = 0.0
    return rgb, depth


def write_png(path, rgb):
    cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


def library_grasps(model, rgb, depth, k=3):
    predictor = GraspPredictor(model, k=k, threshold=-100, min_distance=5)
    return predictor.predict(rgb, fill_depth_holes(depth)).grasps


def run(model, *argv):
    return main([str(model), *map(str, argv), *ARGS])


@pytest.mark.parametrize("depth_kind", ["tiff", "png16", "npy"])
def test_json_holds_the_library_grasps_for_each_depth_format(model, tmp_path, depth_kind):
    rgb, depth = scene()
    write_png(tmp_path / "a.png", rgb)
    extra = []
    if depth_kind == "tiff":
        cv2.imwrite(str(tmp_path / "a_depth.tiff"), depth)
    elif depth_kind == "png16":
        millimetres = np.round(depth * 1000).astype(np.uint16)
        cv2.imwrite(str(tmp_path / "a_depth.png"), millimetres)
        extra = ["--depth-scale", "0.001"]
        depth = millimetres.astype(np.float32) * np.float32(0.001)
    else:
        np.save(tmp_path / "a_depth.npy", depth)
    assert run(model, tmp_path / "a.png", "--top-k", 3, "--out", tmp_path / "out", *extra) == 0
    record = json.loads((tmp_path / "out" / "a.json").read_text())
    want = library_grasps(model, rgb, depth)
    got = record["grasps"]
    assert len(got) == len(want) == 3
    np.testing.assert_allclose([[g["row"], g["col"]] for g in got], want.centres, atol=1e-4)
    np.testing.assert_allclose([g["angle_rad"] for g in got], want.angles, atol=1e-5)
    np.testing.assert_allclose([g["opening_px"] for g in got], want.openings, rtol=1e-5)
    np.testing.assert_allclose([g["quality"] for g in got], want.quality, rtol=1e-5)
    assert [g["rank"] for g in got] == [1, 2, 3] and "x_m" not in got[0]
    assert record["network"]["modality"] == "rgbd" and record["crop"] == {
        "top": 0,
        "left": 20,
        "side": 120,
        "size": 96,
    }
    picture = cv2.imread(str(tmp_path / "out" / "a.png"))
    assert picture.shape[0] == H and picture.shape[1] > W  # the legend to the right
    assert not np.array_equal(picture[:, :W, ::-1], rgb)


def test_intrinsics_add_camera_frame_positions_and_metres(model, tmp_path):
    rgb, depth = scene()
    write_png(tmp_path / "a.png", rgb)
    cv2.imwrite(str(tmp_path / "a_depth.tiff"), depth)
    (tmp_path / "camera.json").write_text(json.dumps(K))
    argv = [tmp_path / "a.png", "--intrinsics", tmp_path / "camera.json", "--out", tmp_path / "o"]
    assert run(model, *argv, "--scale", 0.005) == 0
    filled = fill_depth_holes(depth)
    for g in json.loads((tmp_path / "o" / "a.json").read_text())["grasps"]:
        r, c = round(g["row"]), round(g["col"])
        z = float(np.median(filled[r - 2 : r + 3, c - 2 : c + 3]))
        assert g["z_m"] == pytest.approx(z) and g["depth_m"] == g["z_m"]
        assert g["x_m"] == pytest.approx((g["col"] - 79.5) * z / 100)
        assert g["y_m"] == pytest.approx((g["row"] - 59.5) * z / 100)
        assert g["opening_m"] == pytest.approx(g["opening_px"] * z / 100)
        assert g["jaw_m"] == pytest.approx(g["jaw_px"] * z / 100)


def test_a_folder_gives_one_json_and_picture_per_frame_and_one_csv(model, tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    for name, seed in (("first", 0), ("second", 1)):
        rgb, depth = scene(seed)
        write_png(frames / f"{name}.jpg", rgb)
        np.save(frames / f"{name}_depth.npy", depth)
    (frames / "notes.txt").write_text("ignored")
    assert run(model, frames, "--top-k", 2, "--out", tmp_path / "o") == 0
    names = sorted(p.name for p in (tmp_path / "o").iterdir())
    assert names == ["first.json", "first.png", "grasps.csv", "second.json", "second.png"]
    with open(tmp_path / "o" / "grasps.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["image"], r["rank"]) for r in rows] == [
        ("first", "1"),
        ("first", "2"),
        ("second", "1"),
        ("second", "2"),
    ]
    assert rows[0]["x_m"] == ""


def test_max_opening_keeps_only_grasps_the_gripper_can_take(model, tmp_path):
    rgb, depth = scene()
    write_png(tmp_path / "a.png", rgb)
    cv2.imwrite(str(tmp_path / "a_depth.tiff"), depth)
    assert run(model, tmp_path / "a.png", "--top-k", 50, "--out", tmp_path / "all") == 0
    every = json.loads((tmp_path / "all" / "a.json").read_text())["grasps"]
    limit = float(np.median([g["opening_px"] for g in every]))
    argv = [tmp_path / "a.png", "--top-k", 50, "--max-opening", f"{limit}px"]
    assert run(model, *argv, "--out", tmp_path / "o") == 0
    kept = json.loads((tmp_path / "o" / "a.json").read_text())["grasps"]
    assert [g["row"] for g in kept] == [g["row"] for g in every if g["opening_px"] <= limit]
    assert [g["rank"] for g in kept] == list(range(1, len(kept) + 1)) and 0 < len(kept) < len(every)


@pytest.fixture
def one_line(monkeypatch):
    """Errors as the user sees them: one line, not the traceback the test suite asks for."""
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)


def one_line_error(capsys, code_holder) -> str:
    assert code_holder.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    return err


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("sizes", "a_depth.tiff: depth is 160x100 but a.png is 160x120"),
        ("units", "a_depth.png: integer depth (uint16) in unknown units; give --depth-scale"),
        ("millimetres_as_float", "a_depth.tiff: median depth 599.1 is not plausible in metres"),
        ("corrupt", "a.png: cannot read the colour image (the file is corrupt or not an image)"),
        ("partner", "a.png: no depth file a_depth.tiff/.npy/.png beside it"),
        (
            "metres_without_intrinsics",
            "--max-opening 0.08 m: a length in metres needs --intrinsics",
        ),
    ],
)
def test_bad_inputs_are_one_line_naming_the_file_and_nothing_is_written(
    model, tmp_path, capsys, one_line, case, message
):
    rgb, depth = scene()
    write_png(tmp_path / "a.png", rgb)
    extra = []
    if case == "sizes":
        cv2.imwrite(str(tmp_path / "a_depth.tiff"), depth[:100])
    elif case == "units":
        cv2.imwrite(str(tmp_path / "a_depth.png"), np.round(depth * 1000).astype(np.uint16))
    elif case == "millimetres_as_float":
        cv2.imwrite(str(tmp_path / "a_depth.tiff"), depth * 1000)
    elif case == "corrupt":
        (tmp_path / "a.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
        cv2.imwrite(str(tmp_path / "a_depth.tiff"), depth)
    elif case == "metres_without_intrinsics":
        cv2.imwrite(str(tmp_path / "a_depth.tiff"), depth)
        extra = ["--max-opening", "8cm"]
    with pytest.raises(SystemExit) as code:
        run(model, tmp_path / "a.png", "--out", tmp_path / "out", *extra)
    err = one_line_error(capsys, code)
    kind = "frame size error" if case == "sizes" else "input error"  # pegg.inference.errors
    assert err.startswith(f"pegg: {kind}: ") and message in err
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_outputs_are_not_replaced_without_force(model, tmp_path, capsys, one_line):
    rgb, depth = scene()
    write_png(tmp_path / "a.png", rgb)
    cv2.imwrite(str(tmp_path / "a_depth.tiff"), depth)
    assert run(model, tmp_path / "a.png", "--out", tmp_path / "o") == 0
    before = (tmp_path / "o" / "a.json").read_text()
    capsys.readouterr()  # the first run's warning
    with pytest.raises(SystemExit) as code:
        run(model, tmp_path / "a.png", "--top-k", 1, "--out", tmp_path / "o")
    assert "a.json, a.png, grasps.csv already exist(s)" in one_line_error(capsys, code)
    assert (tmp_path / "o" / "a.json").read_text() == before
    assert run(model, tmp_path / "a.png", "--top-k", 1, "--out", tmp_path / "o", "--force") == 0
    assert len(json.loads((tmp_path / "o" / "a.json").read_text())["grasps"]) == 1


def test_an_exported_model_predicts_the_checkpoints_grasps(model, tmp_path):
    from pegg.inference import export_model

    export_model(model, tmp_path / "ov", "openvino")
    rgb, depth = scene()
    write_png(tmp_path / "a.png", rgb)
    cv2.imwrite(str(tmp_path / "a_depth.tiff"), depth)
    assert run(tmp_path / "ov", tmp_path / "a.png", "--top-k", 3, "--out", tmp_path / "o") == 0
    got = json.loads((tmp_path / "o" / "a.json").read_text())
    want = library_grasps(model, rgb, depth)
    assert got["network"]["backend"] == "openvino"
    np.testing.assert_allclose(
        [[g["row"], g["col"]] for g in got["grasps"]], want.centres, atol=1e-3
    )
    assert all(math.isfinite(g["angle_deg"]) for g in got["grasps"])


@pytest.mark.parametrize("kept_bytes", [None, 0])
def test_each_frame_is_read_once_and_its_plane_fitted_once(
    model, tmp_path, monkeypatch, kept_bytes
):
    """Every frame is checked before anything is written; its plane is fitted then and handed
    to its prediction, and the frame itself is kept for it unless the frames outgrow
    KEPT_FRAME_BYTES (``0``: each is read again, the plane still fitted once)."""
    from pegg.inference.files import predictions
    from pegg.inference.metric import grasps

    frames = tmp_path / "frames"
    frames.mkdir()
    for name, seed in (("first", 0), ("second", 1)):
        rgb, depth = scene(seed)
        write_png(frames / f"{name}.png", rgb)
        cv2.imwrite(str(frames / f"{name}_depth.tiff"), depth)
    (tmp_path / "camera.json").write_text(json.dumps(K))
    calls = {"read": 0, "fit": 0}

    def counted(name, function):
        def wrapper(*args, **kwargs):
            calls[name] += 1
            return function(*args, **kwargs)

        return wrapper

    monkeypatch.setattr(predictions, "read_frame", counted("read", predictions.read_frame))
    monkeypatch.setattr(predictions, "fit_plane", counted("fit", predictions.fit_plane))
    monkeypatch.setattr(grasps, "fit_plane", counted("fit", grasps.fit_plane))
    if kept_bytes is not None:
        monkeypatch.setattr(predictions, "KEPT_FRAME_BYTES", kept_bytes)
    argv = [frames, "--intrinsics", tmp_path / "camera.json", "--scale", 0.005, "--top-k", 2]
    # random weights: the network's own candidates, without the checks that veto them
    assert run(model, *argv, "--no-checks", "--no-jaw-check", "--out", tmp_path / "o") == 0
    assert calls == {"read": 2 if kept_bytes is None else 4, "fit": 2}
    # the handed-over plane is the one the metric path would have fitted itself
    record = json.loads((tmp_path / "o" / "first.json").read_text())
    predictor = GraspPredictor(model, k=2, threshold=-100, min_distance=5, scale=0.005)
    pair = ImagePair("first", frames / "first.png", frames / "first_depth.tiff")
    frame = read_frame(pair, None, read_intrinsics(tmp_path / "camera.json"))
    assert frame.camera is not None
    want = predictor.predict(
        frame.rgb, frame.depth, intrinsics=frame.camera, jaws=False, checks=False
    )
    assert record["metric"]["plane"]["distance_m"] == pytest.approx(want.plane.distance_m)
    got = [[g["row"], g["col"]] for g in record["grasps"]]
    assert len(got) == 2
    np.testing.assert_allclose(got, want.grasps.centres, atol=1e-4)
