"""Specification of the generator's approach views (camera heights and tilts), parallel
generation and the Cornell preset (``pegg-synth --camera-heights --tilt --workers --preset``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from pegg.cli.synth import main
from pegg.data.synthetic import Views, generate_dataset
from pegg.data.synthetic.generator import PRESETS, format_camera, make_scene
from pegg.world import TabletopWorld

SIZE = 96


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != "pegg_synth.json"
    }


def test_workers_do_not_change_a_single_byte(tmp_path):
    views = Views(heights_m=(0.3, 0.5), max_tilt_deg=10.0)
    for workers, name in ((1, "one"), (2, "two")):
        generate_dataset(
            "jacquard", tmp_path / name, 4, size=SIZE, views=views, workers=workers, progress=False
        )
    one, two = _files(tmp_path / "one"), _files(tmp_path / "two")
    assert len(one) == 4 * 5 + 1 and one == two


def test_heights_put_the_table_at_the_drawn_camera_height():
    views = Views(heights_m=(0.25, 0.55))
    with TabletopWorld() as world:
        tables = []
        for index in range(4):
            sample = make_scene(world, format_camera("jacquard", SIZE), 0, index, views=views)
            table = sample.scene.depth[sample.scene.labels == 0]
            assert sample.camera.height_m == pytest.approx(float(np.median(table)), abs=1e-3)
            assert 0.25 <= sample.camera.height_m <= 0.55 and sample.tilt is None
            tables.append(sample.camera.height_m)
    assert np.ptp(tables) > 0.05  # heights really vary from scene to scene


def test_a_tilted_camera_sees_the_table_slope_away():
    views = Views(max_tilt_deg=15.0)
    with TabletopWorld() as world:
        sample = make_scene(world, format_camera("jacquard", SIZE), 0, 1, views=views)
    tilt, azimuth = sample.tilt
    assert 0.0 < tilt <= math.radians(15.0)
    depth = np.where(sample.scene.labels == 0, sample.scene.depth, np.nan)
    rows, cols = np.mgrid[: depth.shape[0], : depth.shape[1]]
    ok = np.isfinite(depth)
    # the table's z-depth is a plane in the image whose slope grows with the tilt: about
    # tan(tilt) * (depth at the centre) / fx per pixel
    a = np.c_[rows[ok], cols[ok], np.ones(ok.sum())]
    slope = np.linalg.lstsq(a, depth[ok], rcond=None)[0][:2]
    expected = math.tan(tilt) * 0.5 / sample.camera.pinhole.fx
    assert np.hypot(*slope) == pytest.approx(expected, rel=0.25)


def test_default_scenes_draw_no_view():
    with TabletopWorld() as world:
        sample = make_scene(world, format_camera("jacquard", SIZE), 0, 0)
    assert sample.tilt is None and sample.camera.height_m == 0.5


@pytest.mark.parametrize(
    ("views", "message"),
    [
        (dict(heights_m=(0.6, 0.3)), "camera heights must be a range MIN-MAX"),
        (dict(max_tilt_deg=45.0), "camera tilt must be within 0..30 degrees"),
    ],
)
def test_bad_views_name_the_range(views, message):
    with pytest.raises(ValueError, match=message):
        Views(**views)


def test_cli_records_the_views_in_the_manifest(tmp_path, capsys):
    out = tmp_path / "set"
    argv = ["--format", "jacquard", "--out", str(out), "--scenes", "2", "--size", str(SIZE)]
    assert main([*argv, "--camera-heights", "0.3-0.4", "--tilt", "5", "--quiet"]) == 0
    manifest = json.loads((out / "pegg_synth.json").read_text())
    assert manifest["views"] == {"heights_m": [0.3, 0.4], "max_tilt_deg": 5.0}
    assert "2 scenes" in capsys.readouterr().out


def test_cli_rejects_a_bad_height_range(capsys, monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)  # the one-line report
    with pytest.raises(SystemExit):
        main(["--format", "jacquard", "--out", "x", "--camera-heights", "0.5-0.2"])
    assert "expected a height H or a range MIN-MAX in metres" in capsys.readouterr().err


def test_cornell_preset_gives_cornell_like_labels(tmp_path):
    out = tmp_path / "cornell"
    assert main(["--preset", "cornell", "--out", str(out), "--scenes", "2", "--quiet"]) == 0
    manifest = json.loads((out / "pegg_synth.json").read_text())
    assert manifest["format"] == "cornell" and manifest["objects"] == [1, 1]
    assert manifest["background"] == "light"
    assert manifest["sampling"]["max_positives"] == 5 and manifest["sampling"]["max_negatives"] == 3
    for cpos in sorted(out.glob("01/pcd*cpos.txt")):
        positives = len(cpos.read_text().splitlines()) // 4
        negatives = len(Path(str(cpos).replace("cpos", "cneg")).read_text().splitlines()) // 4
        assert 1 <= positives <= 5 and negatives <= 3
        rgb = cv2.imread(str(cpos).replace("cpos.txt", "r.png"))
        corner = rgb[:40, :40].reshape(-1, 3).mean(0)
        assert corner.min() > 150  # a pale table


def test_cornell_preset_openings_are_a_centimetre_longer_than_the_default_labels():
    preset = PRESETS["cornell"]
    camera = format_camera("cornell", 0)
    options = dict(objects=(1, 1), background="light", object_set="everyday")
    with TabletopWorld() as world:
        default = make_scene(world, camera, 0, 0, **options)
        cornell = make_scene(
            world, camera, 0, 0, **options, gripper=preset["gripper"], sampling=preset["sampling"]
        )
    assert len(cornell.labels.positives) <= 5 and len(cornell.labels.negatives) <= 3
    # 1 cm margins instead of 5 mm on both sides: 2 x 5 mm at about 11.6 px per cm
    gain = np.mean(cornell.labels.positives.openings) - np.mean(default.labels.positives.openings)
    assert gain > 5.0
