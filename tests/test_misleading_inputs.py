"""Inputs whose refusal used to name the wrong cause, or came after the work: each is one line
that names the flag or file at fault, before the work starts."""

import numpy as np
import pytest

from pegg.inference.errors import InputError
from pegg.inference.files.images import read_depth_metres
from pegg.inference.files.staging import staged_folder
from pegg.inference.metric.tiling import check_region


@pytest.fixture
def one_line(monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)


@pytest.mark.parametrize("scale", ["inf", "nan", "-0.001", "0.0"])
def test_a_depth_scale_that_is_not_a_finite_positive_number_names_the_flag(tmp_path, scale):
    path = tmp_path / "d.npy"
    np.save(path, np.full((4, 4), 500, np.uint16))
    with pytest.raises(InputError, match=rf"^--depth-scale {scale}: expected a finite number"):
        read_depth_metres(path, float(scale))


def test_an_empty_workspace_mask_does_not_blame_a_roi_that_was_not_given():
    with pytest.raises(InputError, match="^the workspace mask has no pixel set"):
        check_region((8, 8), None, np.zeros((8, 8), bool))
    with pytest.raises(InputError, match="roi and workspace mask share no pixel"):
        mask = np.zeros((8, 8), bool)
        mask[0, 0] = True
        check_region((8, 8), (4, 4, 2, 2), mask)


def test_the_loser_of_two_runs_into_one_new_out_keeps_its_files(tmp_path):
    out = tmp_path / "predictions"
    with pytest.raises(InputError) as refused:
        with staged_folder(out, ["a.json"]) as staging:
            (staging / "a.json").write_text("mine")
            out.mkdir()  # what the other run does first: its folder appears whole
            (out / "b.json").write_text("theirs")
    assert str(refused.value) == (
        f"--out {out}: another run created it while this one ran; this run's files were "
        f"kept in {tmp_path / 'predictions-2'} (one --out per run)"
    )
    assert (out / "b.json").read_text() == "theirs" and not (out / "a.json").exists()
    assert (tmp_path / "predictions-2" / "a.json").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["predictions", "predictions-2"]


def test_transfer_refuses_an_out_that_is_a_file_before_generating_any_scene(
    tmp_path, capsys, one_line
):
    from pegg.cli.transfer import main

    (tmp_path / "out").write_text("a file")
    data = tmp_path / "data"
    with pytest.raises(SystemExit) as stop:
        main(["--out", str(tmp_path / "out"), "--data-dir", str(data), "--scenes", "1"])
    assert stop.value.code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        f"pegg: input error: --out {tmp_path / 'out'}: is a file, expected a folder"
    )
    assert not data.exists()  # no scene was generated


def test_an_absurdly_long_focal_length_names_the_intrinsics_not_the_depth_scale(tmp_path):
    import json

    from pegg.inference.files.frames import read_intrinsics

    path = tmp_path / "k.json"
    path.write_text(json.dumps({"fx": 1e300, "fy": 1e300, "cx": 79.5, "cy": 59.5}))
    with pytest.raises(InputError, match=r"focal lengths above 1e\+06 px are no camera's"):
        read_intrinsics(path)
