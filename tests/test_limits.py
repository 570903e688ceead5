"""Bounded work: frames, resampled frames and tile counts past their bounds are refused before
anything is allocated, with one line saying what to change."""

import struct
import zlib

import cv2
import numpy as np
import pytest
from test_export import write_checkpoint

from pegg.camera import PinholeCamera
from pegg.cli.predict import main
from pegg.inference import GraspPredictor
from pegg.inference.errors import InputError
from pegg.inference.files.limits import (
    MAX_FRAME_PIXELS,
    check_canvas,
    check_frame_pixels,
    header_size,
    set_max_megapixels,
)


def png_header_only(path, width, height):
    """A PNG whose header promises ``width x height`` pixels but holds no image data: reading
    it must be refused from the header (a decoder would try to allocate the image)."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + struct.pack(">I", len(ihdr))
        + chunk
        + struct.pack(">I", zlib.crc32(chunk))
    )


@pytest.fixture
def bounds():
    yield
    set_max_megapixels(MAX_FRAME_PIXELS / 2**20)


def test_header_sizes_of_every_image_format(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((70, 90, 3), np.uint8))
    cv2.imwrite(str(tmp_path / "a.jpg"), np.zeros((71, 91, 3), np.uint8))
    cv2.imwrite(str(tmp_path / "a.tiff"), np.zeros((72, 92), np.float32))
    np.save(tmp_path / "a.npy", np.zeros((73, 93), np.float32))
    (tmp_path / "a.txt").write_text("not an image")
    sizes = {p.suffix: header_size(p) for p in sorted(tmp_path.iterdir())}
    assert sizes == {
        ".png": (70, 90),
        ".jpg": (71, 91),
        ".tiff": (72, 92),
        ".npy": (73, 93),
        ".txt": None,
    }


def test_a_huge_frame_file_is_refused_from_its_header(tmp_path, capsys, bounds, monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)  # the one line a user sees
    png_header_only(tmp_path / "huge.png", 20000, 20000)
    np.save(tmp_path / "huge_depth.npy", np.zeros((2, 2), np.float32))
    model = tmp_path / "tiny.ckpt"
    write_checkpoint(model, name="ggcnn2", modality="rgbd", size=96)
    with pytest.raises(SystemExit) as stop:
        main([str(model), str(tmp_path / "huge.png"), "--out", str(tmp_path / "out")])
    assert stop.value.code == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line == (
        f"pegg: input error: {tmp_path / 'huge.png'}: 20000x20000 (381.5 Mpx) is larger than "
        "the 64.0 Mpx a frame may have; downscale it (and its intrinsics), or raise the bound "
        "with --max-megapixels if this machine has the memory"
    )
    assert not (tmp_path / "out").exists()
    # with the bound raised the header passes and the decoder refuses the empty image instead
    with pytest.raises(SystemExit):
        main(
            [
                str(model),
                str(tmp_path / "huge.png"),
                "--max-megapixels",
                "400",
                "--out",
                str(tmp_path / "o"),
            ]
        )
    assert "cannot read the colour image" in capsys.readouterr().err


def test_frame_bound_is_the_one_set():
    check_frame_pixels(8192, 8192)  # 64 Mpx exactly
    with pytest.raises(InputError, match="8193x8192"):
        check_frame_pixels(8192, 8193)
    with pytest.raises(InputError, match="expected a number > 0"):
        set_max_megapixels(0)


def test_an_absurd_focal_length_is_refused_before_resampling():
    predictor = GraspPredictor(
        _tiny_module(), input_size=96, threshold=-100, min_distance=5, scale=0.004
    )
    rgb = np.zeros((120, 160, 3), np.uint8)
    depth = np.full((120, 160), 0.5, np.float32)
    camera = PinholeCamera(width=160, height=120, fx=1.0, fy=1.0, cx=79.5, cy=59.5)
    with pytest.raises(InputError, match=r"^intrinsics/depth scale: resampling this frame"):
        predictor.predict(rgb, depth, intrinsics=camera)
    # the same frame with a plausible focal length runs
    good = PinholeCamera(width=160, height=120, fx=150.0, fy=150.0, cx=79.5, cy=59.5)
    assert predictor.predict(rgb, depth, intrinsics=good).tiling.factor > 0


def test_too_many_tiles_are_refused_even_on_a_small_canvas():
    with pytest.raises(InputError, match=r"asks for 300 network inputs \(at most 256\)"):
        check_canvas(1000, 1000, 300, 5.0, 0.01)
    check_canvas(1000, 1000, 256, 5.0, 0.01)


def _tiny_module():
    from pegg.models.registry import build_model

    return build_model("ggcnn2", in_channels=4)
