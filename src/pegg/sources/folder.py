"""Frames from files and folders, paired as ``pegg-predict`` pairs them
(:func:`pegg.inference.files.images.find_pairs`)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

from pegg.inference.files.frames import Intrinsics, read_frame, read_intrinsics
from pegg.inference.files.images import ImagePair, explicit_pair, find_pairs
from pegg.inference.files.predictions import read_workspace_mask
from pegg.sources.frame import CameraFrame

__all__ = ["FolderSource"]


class FolderSource:
    """The frames of ``inputs`` (colour/depth files or folders; ``depth``: one depth file per
    colour input instead of pairing by name), for a network of ``modality``.

    ``depth_scale``: metres per integer depth unit; ``intrinsics``: the camera of every frame.
    With ``found_metadata`` (off by default, as in ``pegg-predict``: nothing is used unasked)
    a frame without ``intrinsics`` takes the camera metadata found beside it (GraspNet's
    ``meta.mat``, a ``camera_info.yaml``: :class:`ImagePair`'s ``meta``, with its depth scale
    where it states one) and its mask (``workspace_mask.png``). A frame's ``stamp_ns`` is its
    depth (or colour) file's modification time."""

    def __init__(
        self,
        inputs: Sequence[Path],
        modality: str = "rgbd",
        depth_scale: float | None = None,
        intrinsics: Intrinsics | None = None,
        depth: Sequence[Path] = (),
        found_metadata: bool = False,
        frame_id: str = "camera",
    ) -> None:
        if depth:
            self.pairs = [explicit_pair(c, d, modality) for c, d in zip(inputs, depth, strict=True)]
        else:
            self.pairs = find_pairs(list(inputs), modality)
        self.depth_scale, self.intrinsics = depth_scale, intrinsics
        self.found_metadata, self.frame_id = found_metadata, frame_id
        self.count: int | None = len(self.pairs)

    def describe(self) -> str:
        return f"{self.count} frame(s) of files"

    def _intrinsics(self, pair: ImagePair) -> Intrinsics | None:
        if self.intrinsics is not None or not self.found_metadata or pair.meta is None:
            return self.intrinsics
        return read_intrinsics(pair.meta, where=str(pair.meta))

    def __iter__(self) -> Iterator[CameraFrame]:
        for pair in self.pairs:
            frame = read_frame(pair, self.depth_scale, self._intrinsics(pair))
            mask = None
            if self.found_metadata and pair.mask is not None:
                mask = read_workspace_mask(pair.mask)
            path = pair.depth or pair.rgb
            stamp = path.stat().st_mtime_ns if path is not None else 0
            yield CameraFrame(
                pair.name, frame.rgb, frame.depth, frame.camera, stamp, self.frame_id, mask, pair
            )
