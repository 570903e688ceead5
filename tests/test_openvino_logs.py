"""Issue 21, item 8, OpenVINO's part: a corrupt OpenVINO model is one ``pegg:`` line, without the
C++ log lines (absl, the frontends' parse errors) that OpenVINO writes to file descriptor 2."""

from __future__ import annotations

import shutil

import pytest
from test_export import write_checkpoint
from test_one_line_output import run_entry_point

from pegg.inference import InputError, export_model
from pegg.inference.runtimes import OpenVINORuntime

pytestmark = pytest.mark.runtimes  # OpenVINO: a pytest process of its own

PREDICT = "from pegg.cli.predict import main; main()"


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """A tiny GG-CNN2 exported to OpenVINO IR, and a colour / depth frame for it."""
    import cv2
    import numpy as np

    root = tmp_path_factory.mktemp("openvino")
    write_checkpoint(root / "net.ckpt", name="ggcnn2", size=32)
    export_model(root / "net.ckpt", root / "ov", "openvino")
    (root / "frames").mkdir()
    rng = np.random.default_rng(0)
    cv2.imwrite(str(root / "frames" / "a.png"), rng.integers(0, 256, (60, 80, 3), np.uint8))
    np.save(root / "frames" / "a_depth.npy", np.full((60, 80), 0.6, np.float32))
    return root


@pytest.mark.parametrize(
    ("damage", "what"),
    [
        ("garbage", "model.xml"),  # OpenVINO tries its TensorFlow frontend: absl log lines
        ("truncated", "model.bin"),
    ],
)
def test_pegg_predict_on_a_corrupt_openvino_model_is_one_line(exported, tmp_path, damage, what):
    model = tmp_path / "ov"
    shutil.copytree(exported / "ov", model)
    file = model / what
    file.write_bytes(b"garbage <<<\n" if damage == "garbage" else file.read_bytes()[:1000])
    args = ["-c", PREDICT, str(model), str(exported / "frames"), "--out", "out", "--quiet"]
    status, lines = run_entry_point(args, tmp_path)
    assert status == 2
    assert lines == [
        f"pegg: input error: {model / 'model.xml'}: not a readable openvino model (RuntimeError)"
    ]
    assert not (tmp_path / "out").exists()


def test_the_openvino_runtime_names_a_file_it_cannot_read_and_prints_nothing(tmp_path, capfd):
    path = tmp_path / "model.xml"
    path.write_text("garbage <<<\n")
    with pytest.raises(InputError, match=f"^{path}: OpenVINO cannot read it as a model \\("):
        OpenVINORuntime(path)
    assert capfd.readouterr().err == ""


def test_a_sound_openvino_model_runs_and_prints_nothing(exported, capfd):
    import numpy as np

    runtime = OpenVINORuntime(exported / "ov" / "model.xml")
    maps = runtime(np.zeros((1, 4, 32, 32), np.float32))
    assert tuple(maps[0].shape) == (1, 1, 32, 32)
    assert capfd.readouterr().err == ""
