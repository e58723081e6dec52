"""ChArUco boards (pure geometry) against OpenCV's own CharucoBoard, and in scene files."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from dltlab import boards, scene_file
from dltlab.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
PAIR = json.loads((ROOT / "scenes" / "charuco-pair.json").read_text())


def _board(sx=7, sy=5, square=0.04, marker=0.03, **pose):
    p = {"X": 0.0, "Y": 0.0, "Z": 0.0, "omega_deg": 0.0, "phi_deg": 0.0, "kappa_deg": 0.0, **pose}
    return {"squares_x": sx, "squares_y": sy, "square": square, "marker": marker, "pose": p}


@pytest.mark.parametrize("sx,sy", [(5, 4), (7, 5), (9, 6)])
def test_corners_and_markers_are_opencvs(sx, sy):
    b = boards.layout([_board(sx, sy), _board(sx, sy)])[1]
    cvb = boards.cv_board(b, "DICT_4X4_250")
    np.testing.assert_allclose(boards.corners_board(b), cvb.getChessboardCorners()[:, :2], atol=1e-12)
    assert cvb.getIds().ravel().tolist() == list(range(boards.marker_count(b), 2 * boards.marker_count(b)))
    assert b["first_corner_id"] == boards.corner_count(b) == (sx - 1) * (sy - 1)


def test_pose_places_the_board_and_its_face(rng):
    for _ in range(20):
        pose = {"X": rng.uniform(-5, 5), "Y": rng.uniform(-5, 5), "Z": rng.uniform(-5, 5),
                "omega_deg": rng.uniform(-180, 180), "phi_deg": rng.uniform(-80, 80),
                "kappa_deg": rng.uniform(-180, 180)}
        b = _board(**pose)
        R = boards.rotation(b)
        p = np.array([[0.04, 0.08]])
        np.testing.assert_allclose(boards.to_ground(b, p)[0], [pose["X"], pose["Y"], pose["Z"]] + R @ [0.04, 0.08, 0])
        np.testing.assert_allclose(boards.normal(b), -R[:, 2])
    up = _board(omega_deg=180.0)                  # lying on the ground, printed face up
    np.testing.assert_allclose(boards.normal(up), [0, 0, 1], atol=1e-12)


def test_the_board_image_is_opencvs_with_a_white_margin():
    b = boards.layout([_board()])[0]
    img, margin = boards.board_image(b, "DICT_4X4_250", 40)
    assert img.shape == (5 * 40 + 40, 7 * 40 + 40) and margin == pytest.approx(0.5 * 0.04)
    assert img[:20].min() == 1.0 and img[20:60, 20:60].max() == 0.0    # white margin, black first square


def test_scene_files_take_one_board_or_several():
    sc = scene_file.validate(copy.deepcopy(PAIR), "pair")
    assert sc.target_kind == "charuco" and len(sc.boards) == 2 and not sc.planar
    assert sc.ids == list(range(70)) and sc.points.shape == (70, 3)
    one = copy.deepcopy(PAIR)
    b = one["targets"].pop("boards")[0]
    one["targets"].update(b)
    sc1 = scene_file.validate(one, "one")
    assert sc1.planar and len(sc1.ids) == 35           # valid (a dataset renders it); the check refuses it


@pytest.mark.parametrize("change,words", [
    (lambda t: t["boards"][0].update(marker=0.04), "must be smaller than the square"),
    (lambda t: t.update(dictionary="DICT_4X4_50", boards=t["boards"] * 3), "outside DICT_4X4_50"),
    (lambda t: t["boards"][0].pop("pose"), "'pose' is a required property"),
    (lambda t: t.update(size=0.1), "Additional properties"),
])
def test_bad_boards_are_named(change, words):
    d = copy.deepcopy(PAIR)
    change(d["targets"])
    with pytest.raises(InputError, match=None) as exc:
        scene_file.validate(d, "s.json")
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_opencv_draws_what_the_board_geometry_says():
    """The raster's first inner corner is where corners_board puts it (pixel edges)."""
    b = boards.layout([_board()])[0]
    k = 40
    img, margin = boards.board_image(b, "DICT_4X4_250", k)
    x, y = ((boards.corners_board(b)[0] + margin) / b["square"] * k).round().astype(int)
    patch = img[y - 2:y + 2, x - 2:x + 2]
    assert patch[:2, :2].max() == 0.0 and patch[2:, 2:].max() == 0.0 and patch[:2, 2:].min() == 1.0
