"""A stream predicted on worker threads writes what one thread writes, in the same order; the
OpenVINO runtime takes calls from several threads."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from ros_messages import write_bag
from test_sources import ARGS, CAMERA, T0, bag_messages, model, scene  # noqa: F401

from pegg.cli.predict import main
from pegg.inference.files.predictions import PredictionRequest
from pegg.sources.frame import CameraFrame
from pegg.streaming import predict_stream


def folder_files(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_pegg_predict_on_a_bag_writes_the_same_files_with_and_without_workers(model, tmp_path):  # noqa: F811
    bag = tmp_path / "run"
    write_bag(bag, 2, bag_messages(2, frames=5))
    argv = [str(model), "--bag", str(bag), "--format", "poses", "--format", "graspnet"]
    argv += ["--no-jaw-check", "--top-k", "3", "--no-pictures", *ARGS]
    outputs = {}
    for workers in (0, 2, 3):
        out = tmp_path / f"out{workers}"
        assert main([*argv, "--workers", str(workers), "--out", str(out)]) == 0
        outputs[workers] = folder_files(out)
    assert len(outputs[0]) == 5 * 2 + 2  # NAME.json and NAME.npy per frame, csv, poses
    assert outputs[2] == outputs[0] and outputs[3] == outputs[0]
    poses = json.loads(outputs[2]["poses.json"])
    assert [p["image"] for p in poses][::3] == [f"{i:06d}" for i in range(5)]


def request_of(model, out):  # noqa: F811
    return PredictionRequest(
        model,
        (),
        out,
        scale=0.004,
        threshold=-100,
        min_distance=4,
        top_k=2,
        jaw_check=False,
        checks=False,
    )


def test_a_frame_refused_mid_stream_keeps_the_frames_before_it_only(model, tmp_path):  # noqa: F811
    def camera():
        for i in range(5):
            rgb, millimetres = scene(i)
            yield CameraFrame(
                f"{i:06d}", rgb, millimetres / 1000.0, None if i == 2 else CAMERA, T0 + i, "cam"
            )

    out = tmp_path / "out"
    with pytest.raises(Exception, match="000002: --format poses needs the camera's intrinsics"):
        predict_stream(camera(), request_of(model, out), ("poses",), progress=False, workers=2)
    assert sorted(p.name for p in out.iterdir()) == [
        "000000.json",
        "000000.png",
        "000001.json",
        "000001.png",
        "grasps.csv",
        "poses.json",
    ]
    assert {p["image"] for p in json.loads((out / "poses.json").read_text())} == {
        "000000",
        "000001",
    }


def test_a_negative_worker_count_is_refused_in_one_line(model, tmp_path, capsys, monkeypatch):  # noqa: F811
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    bag = tmp_path / "run"
    write_bag(bag, 2, bag_messages(2, frames=1))
    with pytest.raises(SystemExit) as code:
        main(
            [str(model), "--bag", str(bag), *ARGS, "--workers", "-1", "--out", str(tmp_path / "o")]
        )
    assert code.value.code == 2
    assert "--workers -1: expected 0 or more threads" in capsys.readouterr().err


@pytest.mark.runtimes  # OpenVINO: a pytest process of its own
def test_openvino_runtime_called_from_threads_gives_each_input_its_own_maps():
    pytest.importorskip("openvino")
    import torch

    from pegg.inference.runtimes import OpenVINORuntime, openvino_model
    from pegg.models import build_model

    torch.manual_seed(0)
    net = build_model("ggcnn2", in_channels=4).eval()
    runtime = OpenVINORuntime(openvino_model(net, 32), threads=1)
    rng = np.random.default_rng(0)
    inputs = [rng.standard_normal((1, 4, 32, 40)).astype(np.float32) for _ in range(8)]
    alone = [runtime(x).quality.numpy() for x in inputs]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda x: runtime(x).quality.numpy(), inputs))
    for one, other in zip(alone, together, strict=True):
        np.testing.assert_array_equal(one, other)
    assert not np.allclose(alone[0], alone[1])  # the inputs differ, so must their maps


class Built(Exception):
    """Raised by the stand-in predictor builder: the request was seen."""


@pytest.mark.parametrize(
    ("flags", "threads"), [([], 1), (["--workers", "0"], None), (["--threads", "2"], 2)]
)
def test_a_streams_network_threads_leave_a_core_to_the_workers_unless_told(
    model,  # noqa: F811
    tmp_path,
    monkeypatch,
    flags,
    threads,
):
    import os

    import pegg.inference.files.predictions as predictions

    seen = []

    def builder(request):
        seen.append(request.threads)
        raise Built

    monkeypatch.setattr(predictions, "request_predictor", builder)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    bag = tmp_path / "run"
    write_bag(bag, 2, bag_messages(2, frames=1))
    with pytest.raises(Built):
        main([str(model), "--bag", str(bag), *ARGS, *flags, "--out", str(tmp_path / "o")])
    assert seen == [threads]


def test_a_realsense_frame_owns_its_pixels_so_it_can_be_read_ahead():
    from test_sources import FakeAlign, FakeFrame, FakeFrameSet, FakePipeline

    from pegg.sources.realsense import RealSenseSource

    rgb, millimetres = scene()
    buffers = (rgb.copy(), millimetres.astype(np.uint16) * 10)
    sets = [FakeFrameSet(FakeFrame(buffers[0], 7, 0.0, "rgb8"), FakeFrame(buffers[1]))]
    (frame,) = RealSenseSource(FakePipeline(sets), FakeAlign(), max_frames=1)
    buffers[0][:] = 0  # the SDK reuses the memory for a later frame
    buffers[1][:] = 0
    assert np.array_equal(frame.rgb, rgb)
    assert np.allclose(frame.depth, millimetres / 1000.0, atol=1e-6)
