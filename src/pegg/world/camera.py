"""Cameras of the pybullet renderer (CPU TinyRenderer) and the images they make.

A :class:`RenderCamera` is a :class:`pegg.camera.PinholeCamera` plus what OpenGL needs: the
vertical field of view it was made from, the near/far clipping planes and, for the top-down pose,
its height above the table. World frame: the table is the plane ``z = 0``; the top-down camera
looks straight down from ``(0, 0, height_m)`` with world ``+x`` at image ``+col`` and world ``+y``
at image ``-row``. Depth is the z-depth along the optical axis in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pegg.camera import PinholeCamera
from pegg.native_stderr import held_native_stderr

with held_native_stderr():  # the first import prints "pybullet build time: ..." on stderr
    import pybullet as p

__all__ = [
    "RENDERER_AXIS_SHIFT",
    "RenderedFrame",
    "Light",
    "RenderCamera",
    "look_at_view_matrix",
    "random_light",
    "render",
    "tilted_view_matrix",
]

RENDERER_AXIS_SHIFT = (-0.5, 0.5)
"""Where pybullet's TinyRenderer puts the optical axis, ``(row, col)`` pixels from the image centre
``((H - 1) / 2, (W - 1) / 2)``: on row ``H / 2 - 1`` and column ``W / 2`` (measured; checked by
``tests/test_sim.py``). ``PinholeCamera.shifted(*RENDERER_AXIS_SHIFT)`` gives the intrinsics of
the rendered images."""


@dataclass(frozen=True)
class RenderCamera:
    """A camera of the renderer: ``pinhole`` intrinsics, the vertical field of view
    ``fov_y_deg`` (degrees) given to OpenGL, the clipping planes ``near_m`` / ``far_m`` and the
    height ``height_m`` of its top-down pose above the table (metres; ``None`` for a camera posed
    by a view matrix only)."""

    pinhole: PinholeCamera
    fov_y_deg: float
    near_m: float
    far_m: float
    height_m: float | None = None

    @classmethod
    def from_fov(cls, width: int, height: int, fov_y_deg: float, height_m: float) -> RenderCamera:
        """Square pixels, vertical field of view ``fov_y_deg``, top-down at ``height_m`` metres
        (near plane 5 cm, far plane 0.5 m below the table)."""
        pinhole = PinholeCamera.from_fov(width, height, fov_y_deg)
        return cls(pinhole, fov_y_deg, near_m=0.05, far_m=height_m + 0.5, height_m=height_m)

    def depth_from_zbuffer(self, zbuffer: np.ndarray) -> np.ndarray:
        """Metric z-depth (float32, metres) from an OpenGL z-buffer in [0, 1] of this camera:
        ``near * far / (far - (far - near) d)``."""
        near, far = self.near_m, self.far_m
        zbuffer = np.asarray(zbuffer, np.float64)
        return (far * near / (far - (far - near) * zbuffer)).astype(np.float32)

    def projection_matrix(self) -> tuple[float, ...]:
        """pybullet (OpenGL, column-major) projection matrix matching the intrinsics."""
        pinhole = self.pinhole
        return p.computeProjectionMatrixFOV(
            self.fov_y_deg, pinhole.width / pinhole.height, self.near_m, self.far_m
        )

    def at_height(self, height_m: float) -> RenderCamera:
        """This camera's intrinsics and field of view, top-down at ``height_m`` metres (far plane
        0.5 m below the table, as :meth:`from_fov`)."""
        return RenderCamera(self.pinhole, self.fov_y_deg, self.near_m, height_m + 0.5, height_m)

    def _top_down_height(self) -> float:
        if self.height_m is None:
            raise ValueError("RenderCamera: this camera has no top-down pose (height_m is None)")
        return self.height_m

    def view_matrix(self) -> tuple[float, ...]:
        """pybullet (OpenGL, column-major) view matrix of the top-down pose."""
        return look_at_view_matrix([0, 0, self._top_down_height()], [0, 0, 0], [0, 1, 0])

    def tilted_view_matrix(self, tilt_rad: float, azimuth_rad: float) -> tuple[float, ...]:
        """View matrix of this camera at its top-down height, tilted
        (:func:`tilted_view_matrix`)."""
        return tilted_view_matrix(self._top_down_height(), tilt_rad, azimuth_rad)

    def table_half_extent_m(self) -> tuple[float, float]:
        """Half the table area seen from the top-down pose, ``(x, y)`` metres."""
        return self.pinhole.half_extent_m(self._top_down_height())

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel ``(row, col)`` ``(N, 2)`` of world points ``(N, 3)`` metres seen from the
        top-down pose."""
        points = np.asarray(points, dtype=np.float64)
        in_camera = np.stack(
            [points[:, 0], -points[:, 1], self._top_down_height() - points[:, 2]], axis=1
        )
        return self.pinhole.project(in_camera)[0]


@dataclass(frozen=True)
class Light:
    """The renderer's light; a field left ``None`` keeps pybullet's default."""

    direction: tuple[float, ...]
    colour: tuple[float, ...] | None = None
    distance: float | None = None
    ambient: float | None = None
    diffuse: float | None = None
    specular: float | None = None
    shadow: bool = False

    def arguments(self) -> dict:
        """The keyword arguments of ``pybullet.getCameraImage`` for this light."""
        names = {
            "colour": "lightColor",
            "distance": "lightDistance",
            "ambient": "lightAmbientCoeff",
            "diffuse": "lightDiffuseCoeff",
            "specular": "lightSpecularCoeff",
        }
        kwargs = {"lightDirection": list(self.direction), "shadow": int(self.shadow)}
        for field, name in names.items():
            value = getattr(self, field)
            if value is not None:
                kwargs[name] = list(value) if field == "colour" else value
        return kwargs


def random_light(rng: np.random.Generator) -> Light:
    """A random light: direction (elevation 35-90 degrees), a slight tint, the ambient / diffuse /
    specular mix and shadows in 60 % of scenes (drawn in this order from ``rng``)."""
    azimuth, elevation = rng.uniform(0, 2 * math.pi), rng.uniform(math.radians(35), math.pi / 2)
    direction = (
        math.cos(elevation) * math.cos(azimuth),
        math.cos(elevation) * math.sin(azimuth),
        math.sin(elevation),
    )
    tint = 1.0 - rng.uniform(0.0, 0.25, 3)
    ambient = rng.uniform(0.3, 0.7)
    diffuse = rng.uniform(0.3, 0.7)
    specular = rng.uniform(0.0, 0.3)
    shadow = bool(rng.random() < 0.6)
    return Light(direction, tuple(tint), 2.0, ambient, diffuse, specular, shadow)


@dataclass
class RenderedFrame:
    """One rendered image: ``rgb`` ``(H, W, 3)`` uint8, ``depth`` ``(H, W)`` float32 z-depth
    (metres) and ``body_ids`` ``(H, W)`` int (the pybullet body seen at each pixel, -1 none)."""

    rgb: np.ndarray
    depth: np.ndarray
    body_ids: np.ndarray


def look_at_view_matrix(eye, target, up) -> tuple[float, ...]:
    """pybullet (OpenGL, column-major) view matrix of a camera at ``eye`` looking at ``target``
    with ``up`` the image's up direction (world metres)."""
    return p.computeViewMatrix(list(eye), list(target), list(up))


def tilted_view_matrix(height_m: float, tilt_rad: float, azimuth_rad: float) -> tuple[float, ...]:
    """View matrix of a camera ``height_m`` metres above the table, looking at the table's origin
    with its optical axis ``tilt_rad`` from the vertical, leaning towards world azimuth
    ``azimuth_rad`` (the camera stands on the opposite side); ``tilt_rad = 0`` is the top-down
    pose. The image's up direction stays world ``+y`` as in the top-down pose."""
    offset = height_m * math.tan(tilt_rad)
    eye = [-offset * math.cos(azimuth_rad), -offset * math.sin(azimuth_rad), height_m]
    return look_at_view_matrix(eye, [0, 0, 0], [0, 1, 0])


def render(client: int, camera: RenderCamera, view_matrix, light: Light) -> RenderedFrame:
    """Render the scene of pybullet client ``client`` with the TinyRenderer (CPU)."""
    w, h = camera.pinhole.width, camera.pinhole.height
    _, _, rgba, zbuffer, seg = p.getCameraImage(
        w,
        h,
        view_matrix,
        camera.projection_matrix(),
        **light.arguments(),
        renderer=p.ER_TINY_RENDERER,
        physicsClientId=client,
    )
    rgb = np.asarray(rgba, np.uint8).reshape(h, w, 4)[..., :3].copy()
    depth = camera.depth_from_zbuffer(np.asarray(zbuffer).reshape(h, w))
    return RenderedFrame(rgb, depth, np.asarray(seg, np.int64).reshape(h, w))
