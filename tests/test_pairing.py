"""Folder pairing that knows masks, metadata and the layouts cameras and datasets write
(pegg.inference.files.images.find_pairs)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from pegg.inference.errors import InputError
from pegg.inference.files.images import find_pairs, is_mask_name


def touch_images(folder: Path, *names: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix in (".png", ".jpg"):
            cv2.imwrite(str(path), np.zeros((8, 8, 3), np.uint8))
        else:
            path.write_bytes(b"x")
    return folder


def summary(pairs) -> list[tuple]:
    def name(p):
        return None if p is None else str(p.relative_to(p.parents[1]))

    return [(p.name, name(p.rgb), name(p.depth), name(p.mask), name(p.meta)) for p in pairs]


def test_graspnet_example_folder_is_one_frame_with_its_mask_and_meta(tmp_path):
    folder = touch_images(
        tmp_path / "example", "color.png", "depth.png", "workspace_mask.png", "meta.mat"
    )
    assert summary(find_pairs([folder], "rgbd")) == [
        (
            "example",
            "example/color.png",
            "example/depth.png",
            "example/workspace_mask.png",
            "example/meta.mat",
        )
    ]


def test_rgb_and_depth_prefixes_pair_by_number(tmp_path):
    folder = touch_images(
        tmp_path / "dump", "rgb_0001.png", "depth_0001.png", "rgb_0002.png", "depth_0002.png"
    )
    pairs = find_pairs([folder], "rgbd")
    assert [(p.name, p.rgb.name, p.depth.name) for p in pairs] == [
        ("0001", "rgb_0001.png", "depth_0001.png"),
        ("0002", "rgb_0002.png", "depth_0002.png"),
    ]
    depth_only = find_pairs([folder], "d")
    assert [(p.name, p.rgb, p.depth.name) for p in depth_only][0] == (
        "0001",
        None,
        "depth_0001.png",
    )


def test_color_and_depth_suffixes_pair_with_their_own_masks(tmp_path):
    folder = touch_images(
        tmp_path / "cam",
        "a_color.png",
        "a_depth.png",
        "a_mask.png",
        "b_color.png",
        "b_depth.tiff",
        "b_meta.mat",
    )
    assert summary(find_pairs([folder], "rgbd")) == [
        ("a", "cam/a_color.png", "cam/a_depth.png", "cam/a_mask.png", None),
        ("b", "cam/b_color.png", "cam/b_depth.tiff", None, "cam/b_meta.mat"),
    ]


def test_color_and_depth_sub_folders_pair_by_name_with_graspnet_meta(tmp_path):
    scene = touch_images(
        tmp_path / "realsense",
        "rgb/0000.png",
        "rgb/0001.png",
        "depth/0000.png",
        "depth/0001.png",
        "meta/0000.mat",
        "meta/0001.mat",
    )
    assert summary(find_pairs([scene], "rgbd")) == [
        ("0000", "rgb/0000.png", "depth/0000.png", None, "meta/0000.mat"),
        ("0001", "rgb/0001.png", "depth/0001.png", None, "meta/0001.mat"),
    ]


def test_a_sub_folder_frame_without_its_depth_names_the_file_to_add(tmp_path):
    scene = touch_images(tmp_path / "s", "color/0000.png", "color/0001.png", "depth/0000.png")
    with pytest.raises(InputError, match=r"0001.png: no depth file .*depth/0001.tiff"):
        find_pairs([scene], "rgbd")


def test_a_folder_of_masks_and_metadata_only_says_which_names_pair(tmp_path):
    folder = touch_images(tmp_path / "f", "workspace_mask.png", "meta.mat")
    with pytest.raises(InputError) as error:
        find_pairs([folder], "rgbd")
    message = str(error.value)
    assert "it holds meta.mat, workspace_mask.png" in message
    assert "rgb_N.png + depth_N.png" in message and "color/ and depth/ sub-folders" in message


def test_a_mask_or_metadata_given_as_input_says_which_flag_takes_it(tmp_path):
    folder = touch_images(tmp_path / "f", "color.png", "depth.png", "workspace_mask.png")
    (folder / "meta.mat").write_bytes(b"x")
    with pytest.raises(InputError, match="a mask, not a colour or depth image; give it with "):
        find_pairs([folder / "workspace_mask.png"], "rgbd")
    with pytest.raises(InputError, match="camera metadata, not an image; give it with --intr"):
        find_pairs([folder / "meta.mat"], "rgbd")


def test_a_colour_image_without_depth_suggests_renaming_or_depth_flag(tmp_path):
    folder = touch_images(tmp_path / "f", "rgb_0001.png")
    with pytest.raises(InputError) as error:
        find_pairs([folder], "rgbd")
    assert "no depth file 0001_depth.tiff/.npy/.png beside it" in str(error.value)
    assert "--depth FILE" in str(error.value)


@pytest.mark.parametrize(
    ("name", "mask"),
    [
        ("workspace_mask.png", True),
        ("a_mask.png", True),
        ("mask_0001.png", True),
        ("mask.png", True),
        ("masked_scene.png", False),
        ("color.png", False),
    ],
)
def test_mask_names_are_the_word_mask(name, mask):
    assert is_mask_name(Path(name)) is mask


def test_pegg_predict_names_the_metadata_and_mask_it_found_and_uses_neither_unasked(
    tmp_path, capsys
):
    import json

    import torch
    from test_export import write_checkpoint

    from pegg.cli.predict import main

    folder = tmp_path / "scene"
    folder.mkdir()
    cv2.imwrite(str(folder / "color.png"), np.zeros((64, 64, 3), np.uint8))
    cv2.imwrite(str(folder / "depth.png"), np.full((64, 64), 500, np.uint16))
    cv2.imwrite(str(folder / "workspace_mask.png"), np.full((64, 64), 255, np.uint8))
    (folder / "camera_info.json").write_text(json.dumps({"fx": 80, "fy": 80, "cx": 31, "cy": 31}))
    torch.manual_seed(0)
    write_checkpoint(tmp_path / "tiny.ckpt", name="ggcnn2", modality="rgbd", size=32)
    argv = [str(tmp_path / "tiny.ckpt"), str(folder), "--depth-scale", "0.001", "--quiet"]
    assert main([*argv, "--threshold", "-100", "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    assert f"found camera metadata {folder / 'camera_info.json'} beside the frames: give " in err
    assert f"give --workspace-mask {folder / 'workspace_mask.png'} to search only" in err
    record = json.loads((tmp_path / "o" / "scene.json").read_text())
    assert record["intrinsics"] is None  # the centred crop: the metadata was not used unasked
