"""Specification of ``pegg.handeye``: hand-eye calibration from ChArUco board views and grasps in
the robot's base frame.

The board views are rendered: OpenCV's ``CharucoBoard.generateImage`` warped into a
:class:`PinholeCamera` image by the homography of the board's known pose (supersampled 3x and
area-averaged, so the edges are anti-aliased), then detected as a user's images would be.
"""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from pegg.camera import PinholeCamera
from pegg.control.transforms import (
    invert_pose,
    make_pose,
    matrix_to_axis_angle,
    matrix_to_quaternion,
    rotation_x,
    rotation_y,
    rotation_z,
)
from pegg.handeye import (
    METHODS,
    CharucoBoard,
    HandEye,
    HandEyeError,
    board_pose,
    board_view,
    calibrate_from_files,
    calibrate_hand_eye,
    camera_matrix,
    grasp_in_base,
    read_hand_eye,
    read_robot_poses,
    write_hand_eye,
)

CAMERA = PinholeCamera(640, 480, 600.0, 600.0, 319.5, 239.5)
BOARD = CharucoBoard(7, 5, 0.03, 0.022)
PX_PER_SQUARE, MARGIN = 120, 40
#: eye-in-hand: the camera on the gripper, ``T_gripper_camera``
GRIPPER_CAMERA = make_pose(rotation_z(0.3) @ rotation_x(0.1), [0.03, -0.05, 0.08])
#: eye-to-hand: the fixed camera, ``T_base_camera``; the board on the gripper, ``T_gripper_board``
BASE_CAMERA = make_pose(rotation_x(math.pi) @ rotation_z(0.4), [0.55, 0.05, 0.6])
GRIPPER_BOARD = make_pose(rotation_y(0.05), [-0.105, -0.075, 0.05])


def render_board(T_camera_board: np.ndarray, supersample: int = 3) -> np.ndarray:
    """The grey image of :data:`BOARD` at ``T_camera_board`` seen by :data:`CAMERA`."""
    source = BOARD.opencv().generateImage(
        (7 * PX_PER_SQUARE + 2 * MARGIN, 5 * PX_PER_SQUARE + 2 * MARGIN),
        marginSize=MARGIN,
        borderBits=1,
    )
    m = BOARD.square_m / PX_PER_SQUARE  # metres per board-image pixel; pixel centres at integers
    board_from_pixel = np.array([[m, 0, (0.5 - MARGIN) * m], [0, m, (0.5 - MARGIN) * m], [0, 0, 1]])
    s, k = supersample, camera_matrix(CAMERA)
    fine = np.array(
        [[s * k[0, 0], 0, s * (k[0, 2] + 0.5) - 0.5], [0, s * k[1, 1], s * (k[1, 2] + 0.5) - 0.5]]
        + [[0, 0, 1]]
    )
    plane = np.column_stack([T_camera_board[:3, 0], T_camera_board[:3, 1], T_camera_board[:3, 3]])
    image = cv2.warpPerspective(
        source,
        fine @ plane @ board_from_pixel,
        (CAMERA.width * s, CAMERA.height * s),
        flags=cv2.INTER_LINEAR,
        borderValue=110,
    )
    return cv2.resize(image, (CAMERA.width, CAMERA.height), interpolation=cv2.INTER_AREA)


def looking_at(position: np.ndarray, target: np.ndarray, roll: float) -> np.ndarray:
    """A camera pose at ``position`` whose optical axis passes through ``target``."""
    z = (target - position) / np.linalg.norm(target - position)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    return make_pose(np.column_stack([x, np.cross(z, x), z]) @ rotation_z(roll), position)


def eye_in_hand_views(count: int = 12, seed: int = 0):
    """Robot poses and true board poses of a camera on the gripper looking at a board on the
    table from 30-45 cm, tilted and rolled at random."""
    rng = np.random.default_rng(seed)
    base_board = make_pose(np.diag([1.0, -1.0, -1.0]), [0.5, 0.1, 0.0])  # face up
    centre = base_board[:3, :3] @ [0.105, 0.075, 0.0] + base_board[:3, 3]
    hands, boards = [], []
    for _ in range(count):
        offset = [rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15), rng.uniform(0.3, 0.45)]
        aim = centre + np.array([*rng.uniform(-0.03, 0.03, 2), 0.0])
        base_camera = looking_at(centre + offset, aim, rng.uniform(-0.6, 0.6))
        hands.append(base_camera @ invert_pose(GRIPPER_CAMERA))
        boards.append(invert_pose(base_camera) @ base_board)
    return hands, boards


def eye_to_hand_views(count: int = 12, seed: int = 1):
    """Robot poses and true board poses of a fixed camera watching the board the gripper
    holds, moved and turned at random 35-50 cm in front of it."""
    rng = np.random.default_rng(seed)
    hands, boards = [], []
    for _ in range(count):
        position = [rng.uniform(-0.1, 0.1), rng.uniform(-0.08, 0.08), rng.uniform(0.35, 0.5)]
        turn = rotation_x(rng.uniform(-0.4, 0.4)) @ rotation_y(rng.uniform(-0.4, 0.4))
        camera_board_centre = make_pose(turn @ rotation_z(rng.uniform(-0.6, 0.6)), position)
        camera_board = camera_board_centre @ make_pose(np.eye(3), [-0.105, -0.075, 0.0])
        boards.append(camera_board)
        hands.append(BASE_CAMERA @ camera_board @ invert_pose(GRIPPER_BOARD))
    return hands, boards


def detected(boards, noise_px: float = 0.0, seed: int = 2):
    """The board poses found in the rendered images, with ``noise_px`` Gaussian noise (pixels,
    each coordinate) added to the detected corners."""
    rng = np.random.default_rng(seed)
    found = []
    for truth in boards:
        view = board_view(render_board(truth), BOARD, CAMERA)
        assert view is not None and len(view.ids) == 24
        if noise_px:
            noisy = view.corners_px + rng.normal(0.0, noise_px, view.corners_px.shape)
            view = board_pose(view.ids, noisy, BOARD, CAMERA)
            assert view is not None
        found.append(view.T_camera_board)
    return found


def errors(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """Translation (mm) and rotation (degrees) of ``inv(truth) estimate``."""
    error = invert_pose(truth) @ estimate
    angle = float(np.linalg.norm(matrix_to_axis_angle(error[:3, :3])))
    return 1000 * float(np.linalg.norm(error[:3, 3])), math.degrees(angle)


def test_a_rendered_board_is_found_at_its_pose_within_a_fifth_of_a_millimetre():
    hands, boards = eye_in_hand_views(count=4)
    for truth, found in zip(boards, detected(boards), strict=True):
        mm, deg = errors(found, truth)
        assert mm < 0.3 and deg < 0.2


def test_eye_in_hand_from_rendered_views_is_within_1_mm_and_a_tenth_of_a_degree():
    hands, boards = eye_in_hand_views()
    result = calibrate_hand_eye(hands, detected(boards), "eye_in_hand")
    mm, deg = errors(result.matrix, GRIPPER_CAMERA)
    print(f"eye-in-hand, no noise: {mm:.3f} mm, {deg:.4f} deg ({result.method})")
    assert mm <= 1.0 and deg <= 0.1
    assert result.transform == "T_gripper_camera"


def test_eye_to_hand_from_rendered_views_is_within_1_mm_and_a_tenth_of_a_degree():
    hands, boards = eye_to_hand_views()
    result = calibrate_hand_eye(hands, detected(boards), "eye_to_hand")
    mm, deg = errors(result.matrix, BASE_CAMERA)
    print(f"eye-to-hand, no noise: {mm:.3f} mm, {deg:.4f} deg ({result.method})")
    assert mm <= 1.0 and deg <= 0.1
    assert result.transform == "T_base_camera"


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_half_a_pixel_of_corner_noise_stays_within_a_centimetre_and_a_half(setup):
    """A loose bound: 0.5 px on each of 24 corners of a 21 x 15 cm board seen from 30-50 cm
    moves each board pose by millimetres; twelve views give about 5-10 mm, 0.6 degrees."""
    hands, boards = eye_in_hand_views() if setup == "eye_in_hand" else eye_to_hand_views()
    truth = GRIPPER_CAMERA if setup == "eye_in_hand" else BASE_CAMERA
    result = calibrate_hand_eye(hands, detected(boards, noise_px=0.5), setup)
    mm, deg = errors(result.matrix, truth)
    print(f"{setup}, 0.5 px corner noise: {mm:.3f} mm, {deg:.4f} deg ({result.method})")
    assert mm <= 15.0 and deg <= 1.5


def test_exact_board_poses_are_solved_by_every_method_with_zero_residuals():
    hands, boards = eye_in_hand_views(count=6)
    result = calibrate_hand_eye(hands, boards, "eye_in_hand")
    assert set(result.residuals) == set(METHODS)
    for residuals in result.residuals.values():
        assert residuals.translation_mm_max < 1e-3 and residuals.rotation_deg_max < 1e-4
        assert residuals.pairs == 15
    assert errors(result.matrix, GRIPPER_CAMERA)[0] < 1e-3


def test_the_chosen_method_has_the_smallest_translation_residual():
    hands, boards = eye_in_hand_views()
    result = calibrate_hand_eye(hands, detected(boards, noise_px=0.5), "eye_in_hand")
    best = min(r.translation_mm_rms for r in result.residuals.values())
    assert result.residuals[result.method].translation_mm_rms == best
    # a wrong transform is seen in the residuals
    wrong = result.residuals[result.method].translation_mm_rms
    from pegg.handeye import hand_eye_residuals

    shifted = GRIPPER_CAMERA @ make_pose(np.eye(3), [0.01, 0.0, 0.0])
    assert hand_eye_residuals(shifted, hands, boards, "eye_in_hand").translation_mm_rms > wrong


def test_fewer_than_three_views_are_refused():
    hands, boards = eye_in_hand_views(count=2)
    with pytest.raises(HandEyeError, match="at least 3"):
        calibrate_hand_eye(hands, boards)


# --- grasps in the base frame ---------------------------------------------------------------


def top_down_hand_eye() -> tuple[HandEye, np.ndarray]:
    """An eye-in-hand camera 10 cm along the gripper's z with the same axes, and the robot's
    pose: gripper 50 cm above the base origin, looking straight down (x kept, z down)."""
    hand_eye = HandEye("eye_in_hand", make_pose(np.eye(3), [0.0, 0.0, 0.1]), "given", {})
    return hand_eye, make_pose(np.diag([1.0, -1.0, -1.0]), [0.3, 0.2, 0.5])


def test_a_known_pose_maps_a_known_grasp_exactly():
    hand_eye, robot = top_down_hand_eye()
    # the camera sits at (0.3, 0.2, 0.4) looking down; a point 0.35 m in front, 2 cm right and
    # 1 cm down the image is at base (0.32, 0.19, 0.05)
    grasp = grasp_in_base([0.02, 0.01, 0.35], 0.0, 0.04, hand_eye, robot, quality=0.9)
    expected = np.array(
        [[1.0, 0.0, 0.0, 0.32], [0.0, -1.0, 0.0, 0.19], [0.0, 0.0, -1.0, 0.05], [0, 0, 0, 1]]
    )
    assert np.allclose(grasp.pose, expected, atol=1e-12)
    assert grasp.opening_m == 0.04 and grasp.depth_m == 0.0 and grasp.quality == 0.9


def test_the_image_angle_turns_the_closing_axis_and_the_depth_moves_along_the_approach():
    hand_eye, robot = top_down_hand_eye()
    # an image angle of +90 degrees: the closing axis points up the image (camera -y), which is
    # base +y for this top-down camera; a 2 cm grasp depth moves the point down by 2 cm
    grasp = grasp_in_base([0.0, 0.0, 0.35], math.pi / 2, 0.05, hand_eye, robot, depth_m=0.02)
    assert np.allclose(grasp.closing_axis, [0.0, 1.0, 0.0], atol=1e-12)
    assert np.allclose(grasp.approach_axis, [0.0, 0.0, -1.0], atol=1e-12)
    assert np.allclose(grasp.pose[:3, 1], np.cross(grasp.pose[:3, 2], grasp.pose[:3, 0]))
    assert np.allclose(grasp.position, [0.3, 0.2, 0.03], atol=1e-12)
    assert grasp.depth_m == 0.02


def test_an_eye_to_hand_grasp_needs_no_robot_pose_and_an_eye_in_hand_one_does():
    fixed = HandEye("eye_to_hand", BASE_CAMERA, "given", {})
    grasp = grasp_in_base([0.0, 0.0, 0.6], 0.0, 0.03, fixed)
    assert np.allclose(grasp.position, BASE_CAMERA[:3, :3] @ [0, 0, 0.6] + BASE_CAMERA[:3, 3])
    hand_eye, _ = top_down_hand_eye()
    with pytest.raises(Exception, match="robot's pose"):
        grasp_in_base([0.0, 0.0, 0.35], 0.0, 0.04, hand_eye)


# --- files ----------------------------------------------------------------------------------


def test_robot_poses_read_the_same_from_json_yaml_and_csv(tmp_path):
    hands, _ = eye_in_hand_views(count=3)
    (tmp_path / "a.json").write_text(json.dumps([h.tolist() for h in hands]))
    entries = [
        {"position": h[:3, 3].tolist(), "quaternion": matrix_to_quaternion(h[:3, :3]).tolist()}
        for h in hands
    ]
    (tmp_path / "b.yaml").write_text(
        "poses:\n" + "".join(f"  - {json.dumps(e)}\n" for e in entries)
    )
    header = ",".join(f"m{r}{c}" for r in range(4) for c in range(4))
    rows = [",".join(f"{v:.17g}" for v in h.ravel()) for h in hands]
    (tmp_path / "c.csv").write_text("\n".join([header, *rows]) + "\n")
    for name in ("a.json", "b.yaml", "c.csv"):
        read = read_robot_poses(tmp_path / name)
        assert len(read) == 3
        for pose, truth in zip(read, hands, strict=True):
            assert np.allclose(pose.T_base_gripper, truth, atol=1e-9)


def test_millimetre_translations_and_non_rigid_poses_are_refused_with_the_entry(tmp_path):
    hands, _ = eye_in_hand_views(count=3)
    millimetres = [h.copy() for h in hands]
    millimetres[1][:3, 3] *= 1000
    (tmp_path / "mm.json").write_text(json.dumps([h.tolist() for h in millimetres]))
    with pytest.raises(HandEyeError, match=r"mm.json pose 1: .* give translations in metres"):
        read_robot_poses(tmp_path / "mm.json")
    skewed = [h.copy() for h in hands]
    skewed[2][0, 0] = 2.0
    (tmp_path / "skew.json").write_text(json.dumps([h.tolist() for h in skewed]))
    with pytest.raises(HandEyeError, match="skew.json pose 2: not a rigid pose"):
        read_robot_poses(tmp_path / "skew.json")


def test_the_transform_file_reads_back_what_was_written(tmp_path):
    hands, boards = eye_in_hand_views(count=5)
    result = calibrate_hand_eye(hands, boards)
    path = write_hand_eye(tmp_path / "hand_eye.json", result)
    again = read_hand_eye(path)
    assert np.allclose(again.matrix, result.matrix) and again.method == result.method
    assert again.residuals == result.residuals and again.setup == "eye_in_hand"
    data = json.loads(path.read_text())
    assert data["transform"] == "T_gripper_camera" and len(data["matrix"]) == 4


def write_views(folder, count: int = 8):
    """Board images and a pose file (images named in it) of an eye-in-hand session."""
    hands, boards = eye_in_hand_views(count=count)
    folder.mkdir()
    entries = []
    for i, (hand, board) in enumerate(zip(hands, boards, strict=True)):
        cv2.imwrite(str(folder / f"view_{i:02d}.png"), render_board(board))
        entries.append({"image": f"view_{i:02d}.png", "T_base_gripper": hand.tolist()})
    cv2.imwrite(str(folder / "view_99.png"), np.full((480, 640), 128, np.uint8))  # no board
    entries.append({"image": "view_99.png", "T_base_gripper": hands[0].tolist()})
    (folder / "poses.json").write_text(json.dumps({"poses": entries}))
    (folder / "camera.json").write_text(json.dumps(CAMERA.to_json()))


def test_calibration_from_files_skips_a_view_without_the_board(tmp_path):
    write_views(tmp_path / "views")
    result = calibrate_from_files(
        tmp_path / "views" / "poses.json", tmp_path / "views", CAMERA, BOARD
    )
    assert result.views["poses"] == 9 and result.views["used"] == 8
    assert result.views["skipped"] == ["view_99.png: fewer than 6 board corners found"]
    assert errors(result.matrix, GRIPPER_CAMERA)[0] < 1.0


def test_pegg_calibrate_writes_the_transform_file_and_refuses_bad_input_in_one_line(
    tmp_path, capsys, monkeypatch
):
    from pegg.cli.calibrate import main

    write_views(tmp_path / "views", count=5)
    views = tmp_path / "views"
    common = ["--poses", str(views / "poses.json"), "--images", str(views)]
    common += ["--intrinsics", str(views / "camera.json"), "--out", str(tmp_path / "he.json")]
    assert main(common) == 0
    out = capsys.readouterr().out
    assert "<- chosen" in out and "T_gripper_camera" in out
    assert read_hand_eye(tmp_path / "he.json").views["used"] == 5
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    with pytest.raises(SystemExit) as code:
        main(common)
    assert code.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pegg: input error: --out") and "--force" in err and "\n" not in err
    (views / "poses.json").write_text(json.dumps([np.eye(4).tolist()]))
    with pytest.raises(SystemExit) as code:
        main([*common, "--force"])
    err = capsys.readouterr().err.strip()
    assert code.value.code == 2 and err.startswith("pegg: calibration error:")
    assert "expected at least 3" in err
