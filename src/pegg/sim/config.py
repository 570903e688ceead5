"""Settings of the grasping simulation (:class:`SimConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

from pegg.world.options import OBJECT_SETS

__all__ = ["MIN_CAMERA_SIZE", "SimConfig"]

#: The smallest camera image side the simulation renders (pixels).
MIN_CAMERA_SIZE = 32


@dataclass(frozen=True)
class SimConfig:
    """Settings of the grasping simulation (metres, seconds, degrees, pixels); ``avoid_m``:
    the grasper's memory of missed clutter attempts (:class:`~pegg.control.ClosedLoopGrasper`'s
    ``avoid_m``; 0 retries a missed grasp unchanged)."""

    camera_size: int = 160
    fov_y_deg: float = 40.0
    start_height_m: float = 0.5
    scene_height_m: float = 0.6
    control_hz: float = 20.0
    max_cycles: int = 150
    give_up_cycles: int = 10
    approach_m: float = 0.2
    grasp_depth_m: float = 0.03
    min_tcp_height_m: float = 0.004
    opening_margin_m: float = 0.01
    descend_speed: float = 0.15
    lift_m: float = 0.25
    success_height_m: float = 0.10
    object_set: str = "everyday"
    background: str = "textured"
    clutter_objects: int = 5
    attempts_per_object: float = 2.0
    shift_m: tuple[float, float] = (0.10, 0.13)
    turn_deg: tuple[float, float] = (25.0, 45.0)
    disturbance_start_s: float = 0.3
    disturbance_duration_s: float = 1.2
    stereo: bool = False
    avoid_m: float = 0.0

    def __post_init__(self) -> None:
        if self.object_set not in OBJECT_SETS:
            raise ValueError(f"SimConfig.object_set must be one of {OBJECT_SETS}")
        if self.camera_size < MIN_CAMERA_SIZE or self.control_hz <= 0 or self.clutter_objects < 1:
            raise ValueError(
                f"SimConfig: need camera_size >= {MIN_CAMERA_SIZE}, control_hz > 0 and "
                "clutter_objects >= 1; got "
                f"{self.camera_size}, {self.control_hz}, {self.clutter_objects}"
            )
        if not self.avoid_m >= 0:
            raise ValueError(f"SimConfig.avoid_m must be >= 0; got {self.avoid_m}")
