"""What makes a scene look like a real camera's: the sensor model, field of view, table, bin,
shiny objects and colour jitter (:class:`SceneStyle`).

``pegg-synth`` scenes without a style keep their original look (the stereo-like sensor, the
``background``'s table, the format's field of view). A style draws its choices per scene from the
scene's generator (:meth:`TabletopWorld.render_scene` and ``pegg.data.synthetic.make_scene``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from pegg.world.camera import RenderCamera
from pegg.world.sensor import SENSORS
from pegg.world.textures import TABLE_STYLES

__all__ = ["SceneStyle"]


def _check_range(name: str, value: tuple[float, float] | None, lo: float, hi: float) -> None:
    if value is not None and not lo <= value[0] <= value[1] <= hi:
        raise ValueError(
            f"{name} must be a range MIN-MAX with {lo} <= MIN <= MAX <= {hi}; got {value}"
        )


@dataclass(frozen=True)
class SceneStyle:
    """Per-scene draws of a realistic scene.

    - ``sensors``: depth sensor models (:data:`pegg.world.sensor.SENSORS`), one per scene with
      equal odds;
    - ``fov_y_deg``: vertical field of view range (degrees, 20-90; ``None``: the format's);
    - ``tables``: table styles (:data:`pegg.world.textures.TABLE_STYLES`), one per scene with
      equal odds (empty: the ``background``'s table);
    - ``bin_probability`` (0-1): the odds of a bin, four walls 3-8 cm high around the objects;
    - ``shiny_probability`` (0-1): each object's odds of a specular (shiny) surface, which the
      ``industrial`` sensor cannot see on its highlights;
    - ``colour_jitter`` (0-1): strength of the rendered image's brightness, white balance,
      gamma and noise jitter (1: gains +-30 %, channel gains +-15 %, gamma x/ 1.35, noise 3 of
      255).
    """

    sensors: tuple[str, ...] = ("stereo",)
    fov_y_deg: tuple[float, float] | None = None
    tables: tuple[str, ...] = ()
    bin_probability: float = 0.0
    shiny_probability: float = 0.0
    colour_jitter: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "sensors", tuple(self.sensors))
        object.__setattr__(self, "tables", tuple(self.tables))
        if self.fov_y_deg is not None:
            object.__setattr__(self, "fov_y_deg", tuple(float(v) for v in self.fov_y_deg))
        if not self.sensors:
            raise ValueError(f"sensors must name at least one of {', '.join(SENSORS)}")
        for name in self.sensors:
            if name not in SENSORS:
                raise ValueError(f"sensor must be one of {', '.join(SENSORS)}; got {name!r}")
        for name in self.tables:
            if name not in TABLE_STYLES:
                raise ValueError(
                    f"table style must be one of {', '.join(TABLE_STYLES)}; got {name!r}"
                )
        _check_range("field of view (degrees)", self.fov_y_deg, 20.0, 90.0)
        for name in ("bin_probability", "shiny_probability", "colour_jitter"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be within 0..1; got {getattr(self, name)}")

    def draw_camera(self, rng: np.random.Generator, camera: RenderCamera) -> RenderCamera:
        """``camera`` with a field of view drawn from :attr:`fov_y_deg` (same image size and
        height); unchanged (and nothing drawn) without a range."""
        if self.fov_y_deg is None:
            return camera
        fov = float(rng.uniform(*self.fov_y_deg))
        pinhole = camera.pinhole
        assert camera.height_m is not None, "draw_camera needs a top-down camera (height_m)"
        return RenderCamera.from_fov(pinhole.width, pinhole.height, fov, camera.height_m)

    def draw_table(self, rng: np.random.Generator, background: str) -> str:
        """The scene's table style: one of :attr:`tables`, or ``background`` if there are none."""
        if not self.tables:
            return background
        return self.tables[int(rng.integers(len(self.tables)))]

    def draw_sensor(self, rng: np.random.Generator) -> str:
        """The scene's sensor model, one of :attr:`sensors`."""
        return self.sensors[int(rng.integers(len(self.sensors)))]

    def jitter_colours(self, rng: np.random.Generator, rgb: np.ndarray) -> np.ndarray:
        """``rgb`` (H, W, 3) uint8 with brightness, channel gains, gamma and noise jittered by
        :attr:`colour_jitter`; unchanged (nothing drawn) at 0."""
        s = self.colour_jitter
        if s <= 0.0:
            return rgb
        gain = 1.0 + rng.uniform(-0.3, 0.3) * s
        channels = 1.0 + rng.uniform(-0.15, 0.15, 3) * s
        gamma = math.exp(rng.uniform(-0.3, 0.3) * s)
        image = (rgb.astype(np.float32) / 255.0) ** gamma * gain * channels.astype(np.float32)
        image = image * 255.0 + rng.normal(0.0, 3.0 * s, rgb.shape).astype(np.float32)
        if rng.random() < 0.5 * s:
            image = np.asarray(cv2.GaussianBlur(image, (0, 0), 0.5))
        return np.clip(np.round(image), 0, 255).astype(np.uint8)

    def to_json(self) -> dict:
        return asdict(self)
