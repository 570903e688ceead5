"""Physics-checked scoring: execute an image's predicted grasp open loop in pybullet.

The local counterpart of Jacquard's simulated grasp trial. A scene of a ``pegg-synth``
Jacquard-layout dataset is rebuilt exactly (the generator is deterministic: same manifest, same
scene index, same objects and poses) in a :class:`~pegg.sim.world.GraspWorld`, the simulator's
gripper is added, and the grasp, given in the network input's pixels, is executed:

1. scaled to the dataset image (the loader resizes the whole image to the input size), its
   centre back-projected with the renderer's (noise-free) depth through the camera that took the
   image (top-down or tilted, :class:`pegg.data.synthetic.Views`), its opening and jaw converted
   to metres at that depth (:func:`pegg.control.transforms.image_grasp_to_world`);
2. the gripper is put ``approach_m`` back along the camera's optical axis from the grasp, with
   the fingers turned to the grasp's angle, then :func:`pegg.sim.attempt.execute_grasp` opens,
   descends, closes, lifts and holds exactly as in a closed-loop attempt;
3. the grasp succeeds when an object is lifted (the simulator's success rule).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pegg.control.transforms import image_grasp_to_world, invert_pose, make_pose
from pegg.data.jacquard import jacquard_label_files
from pegg.data.synthetic.generator import Views, format_camera, make_scene
from pegg.data.synthetic.writers import read_manifest
from pegg.geometry import Grasps
from pegg.labeller import Sampling
from pegg.sim.attempt import execute_grasp
from pegg.sim.config import SimConfig
from pegg.sim.robot import GL_FROM_CV
from pegg.sim.world import GraspWorld
from pegg.world import RENDERER_AXIS_SHIFT, RenderCamera, SceneStyle

__all__ = ["PhysicsChecker", "camera_pose"]

_SCENE = re.compile(r"scene(\d+)")


def camera_pose(camera: RenderCamera, tilt: tuple[float, float] | None) -> np.ndarray:
    """``T_world_camera`` (camera frame x right, y down, z forward) of a generator camera,
    top-down (``tilt`` ``None``) or tilted (:meth:`RenderCamera.tilted_view_matrix`)."""
    view = camera.view_matrix() if tilt is None else camera.tilted_view_matrix(*tilt)
    world_to_gl = np.asarray(view, dtype=np.float64).reshape(4, 4).T  # column-major -> rows
    return invert_pose(world_to_gl) @ GL_FROM_CV


class PhysicsChecker:
    """Executes grasps on the scenes of the ``pegg-synth`` Jacquard dataset at ``root``, whose
    images a network saw resized to ``input_size`` pixels. ``config`` sets the gripper's motion
    (:class:`~pegg.sim.config.SimConfig`: approach distance, grasp depth, lift, success height).
    """

    def __init__(self, root: str | Path, input_size: int, config: SimConfig | None = None):
        self.root = Path(root).expanduser()
        manifest = read_manifest(self.root)
        if manifest is None or manifest.get("format") != "jacquard":
            raise ValueError(
                f"physics=true needs a pegg-synth Jacquard-layout dataset: {self.root} has no "
                "pegg_synth.json of format jacquard (the scenes must be rebuilt from it)"
            )
        if not manifest.get("complete"):
            raise ValueError(f"physics=true: the pegg-synth dataset at {self.root} is incomplete")
        self.manifest = manifest
        self.size = int(manifest["size"][0])
        self.input_size = int(input_size)
        self.config = config or SimConfig()
        views = manifest.get("views")
        self.views = (
            None
            if views is None
            else Views(
                heights_m=None if views["heights_m"] is None else tuple(views["heights_m"]),
                max_tilt_deg=float(views["max_tilt_deg"]),
            )
        )
        sampling = manifest.get("sampling")
        self.sampling = None if sampling is None else Sampling(**sampling)
        style = manifest.get("style")
        self.style = None if style is None else SceneStyle(**style)
        self.labels = jacquard_label_files(self.root)

    def scene_of(self, image: int | str | Path) -> int:
        """The generator's scene number of ``image``: a position in the folder's label files
        (sorted by path), or a label file / image name (``..._scene<k>...``)."""
        name = self.labels[image].name if isinstance(image, int) else Path(image).name
        match = _SCENE.search(name)
        if match is None:
            raise ValueError(f"{image}: not a pegg-synth scene file or image name")
        return int(match.group(1))

    def __call__(self, image: int | str | Path, grasp: Grasps) -> bool:
        """Whether grasp ``grasp`` (length 1, network-input pixels) on ``image`` (see
        :meth:`scene_of`; evaluation passes each image's label file) lifts an object."""
        m, cfg = self.manifest, self.config
        scale = self.size / self.input_size
        with GraspWorld(cfg) as world:
            sample = make_scene(
                world.world,
                format_camera("jacquard", self.size),
                int(m["seed"]),
                self.scene_of(image),
                tuple(m["objects"]),
                m["background"],
                m["object_set"],
                views=self.views,
                sampling=self.sampling,
                style=self.style,
            )
            world.add_gripper()
            scaled = Grasps(
                np.asarray(grasp.centres, np.float64) * scale,
                np.asarray(grasp.angles, np.float64),
                np.asarray(grasp.openings, np.float64) * scale,
                np.asarray(grasp.jaws, np.float64) * scale,
            )
            K = sample.camera.pinhole.shifted(*RENDERER_AXIS_SHIFT)
            target = image_grasp_to_world(
                scaled, sample.scene.depth, K, camera_pose(sample.camera, sample.tilt)
            )
            if target is None:
                return False
            rotation = target.rotation
            start = make_pose(rotation, target.position - cfg.approach_m * rotation[:, 2])
            world.gripper.teleport(start, world.gripper.full_opening_m)
            world.wait(0.1)
            lifted, _ = execute_grasp(world, target, rotation)
        return bool(lifted)
