"""The check's camera model (``check.observe``), pure: its fits never leave the valid region
or raise for matches they cannot fit, they fall back in order, and the reasons the
detectors give from its footprints."""

import cv2
import numpy as np
import pytest

from dltlab import boards, fields, scene_file
from dltlab.check.observe import MAX_SCALE_FACTOR, CameraModel, _pose_vector
from dltlab.core.frames import project_to_pixels
from dltlab.detect import Detections
from dltlab.detect.aruco import MIN_CONTRAST, _low_contrast
from dltlab.detect.charuco import explain_charuco

W, H, PITCH = 960, 640, 0.01


def _aruco_scene(approx=(3.0, 0.05, 0.02), n=40, seed=0):
    """Markers on three heights seen 35 degrees oblique from 5 m, the approximation off by
    ``approx`` (degrees, share of the distance, focal share)."""
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.uniform(-1.2, 1.2, n), rng.uniform(-0.8, 0.8, n), rng.choice([0.0, 0.3, 0.6], n)])
    return scene_file.validate({
        "name": "observe test",
        "camera": {"xp_mm": 0.02, "yp_mm": -0.01, "cx_mm": 8.0, "cy_mm": 8.04, "alpha_rad": 0.0,
                   "X0": 0.0, "Y0": -2.9, "Z0": 4.1, "omega_deg": 35.0, "phi_deg": 1.0, "kappa_deg": 4.0,
                   "width_px": W, "height_px": H, "pixel_pitch_mm": PITCH},
        "targets": {"kind": "aruco", "size": 0.05, "normal": [0, 0, 1], "dictionary": "DICT_4X4_250",
                    "points": fields.points_json(X)},
        "render": {"engine": "CYCLES", "seed": 0},
        "approximate": {"angle_deg": approx[0], "position": approx[1] * 5.0, "focal_fraction": approx[2], "seed": 1},
    }, "observe test")


def _truth(sc):
    return project_to_pixels(sc.points, sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm).uv


@pytest.mark.parametrize("n", [4, 6, 11])
def test_the_pose_fit_from_a_rough_start_predicts_every_target(n):
    """A few matches (the pose fit's domain) and the approximation off by the full tolerance
    on all three errors: every prediction within its bound of the truth."""
    sc = _aruco_scene()
    uv = _truth(sc)
    k = np.random.default_rng(n).choice(len(sc.ids), n, replace=False)
    p = CameraModel(sc).predict([sc.ids[i] for i in k], uv[k])
    assert p is not None and p.source.startswith("the camera's pose and principal distance")
    assert (np.linalg.norm(p.uv - uv, axis=1) <= p.err_px).all()


def test_matches_no_camera_explains_never_make_the_focal_scale_negative():
    """Matches reflected through the image centre are the image of a camera with a negative
    principal distance and the same pose: the fit, in the log of the focal scale, cannot go
    there, ends away from them, and says so; what predicts then is the coarse alignment,
    and nothing raises."""
    sc = _aruco_scene()
    uv = _truth(sc)
    k = np.arange(8)
    mirrored = np.array([W - 1, H - 1]) - uv[k]
    m = CameraModel(sc)
    p = m.predict([sc.ids[i] for i in k], mirrored)
    assert any(n.startswith("the pose fit to") and "diverged" in n for n in m.notes), m.notes
    assert p is not None and p.source.startswith("the coarse alignment")
    assert np.isfinite(p.uv[k]).all()


def test_a_diverged_pose_fit_is_named():
    """A fit's end is no camera of its matches where the focal scale left the factor
    MAX_SCALE_FACTOR, a match is behind the camera, or the median residual is over 3 px."""
    sc = _aruco_scene()
    v = _pose_vector(sc.eop)
    ok = np.full((5, 2), 0.1)
    assert CameraModel._diverged(v, ok) == ""
    big = v.copy()
    big[6] = np.log(1.01 * MAX_SCALE_FACTOR)
    assert CameraModel._diverged(big, ok).startswith("principal distance scaled by")
    assert CameraModel._diverged(v, np.vstack([ok, [np.nan, np.nan]])) == "it puts matched targets behind the camera"
    assert CameraModel._diverged(v, np.full((5, 2), 3.0)).startswith("median residual")


def test_the_coarse_alignment_takes_the_approximation_onto_the_matches():
    """Where the fits fail, the approximate prediction (footprints included) is taken onto
    the matches by a homography: at the matches it is within its bound, and the footprints
    moved with it."""
    sc = _aruco_scene()
    uv = _truth(sc)
    m = CameraModel(sc)
    k = np.arange(10)
    p = m._fit_homography([sc.ids[i] for i in k], k, uv[k])
    assert (np.linalg.norm(p.uv[k] - uv[k], axis=1) <= p.err_px[k]).all()
    first = m._approximate()
    assert np.linalg.norm(p.uv - uv, axis=1).max() < np.linalg.norm(first.uv - uv, axis=1).max()
    centres = np.nanmean(p.footprints.target_px, axis=1)
    assert np.linalg.norm(centres - p.uv, axis=1).max() < 2.0            # the outlines went along


def test_a_marker_below_the_frames_contrast_is_named():
    """A missing marker whose predicted image spans less than MIN_CONTRAST of the full scale
    is below the frame's contrast; one at full contrast is not."""
    sc = _aruco_scene(approx=(0.0, 0.0, 0.0))
    m = CameraModel(sc)
    pred = m.predict(list(sc.ids), _truth(sc))
    fp = pred.footprints
    img = np.full((H, W), 0.3, np.float32)
    assert _low_contrast(img, pred, 0).startswith("below the frame's contrast")
    cv2.fillConvexPoly(img, np.round(fp.target_hull(1) * 16).astype(np.int32), 1.0, cv2.LINE_8, 4)
    inner = fp.target_hull(1).mean(axis=0)
    cv2.circle(img, tuple(int(v) for v in inner), 3, 0.0, -1)
    assert _low_contrast(img, pred, 1) is None
    assert 0 < MIN_CONTRAST < 1


def _two_boards():
    """Board 1, 0.2 m nearer the camera, covers the right half of board 0; the camera looks
    straight down at them from 1.2 m."""
    def board(x, z):
        return {"squares_x": 6, "squares_y": 5, "square": 0.04, "marker": 0.03,
                "pose": {"X": x, "Y": -0.1, "Z": z, "omega_deg": 180.0, "phi_deg": 0.0, "kappa_deg": 0.0}}
    return scene_file.validate({
        "name": "two boards",
        "camera": {"xp_mm": 0.0, "yp_mm": 0.0, "cx_mm": 8.0, "cy_mm": 8.0, "alpha_rad": 0.0,
                   "X0": 0.05, "Y0": 0.0, "Z0": 1.2, "omega_deg": 0.0, "phi_deg": 0.0, "kappa_deg": 0.0,
                   "width_px": W, "height_px": H, "pixel_pitch_mm": PITCH},
        "targets": {"kind": "charuco", "dictionary": "DICT_4X4_250", "boards": [board(-0.1, 0.0), board(0.02, 0.2)]},
        "render": {"engine": "CYCLES", "seed": 0},
    }, "two boards")


def test_charuco_corners_a_nearer_board_covers_are_hidden():
    """The corners of board 0 under board 1's image are hidden by it, found or not; its other
    corners and all of board 1's are untouched; a corner not found and not hidden is missing
    with its reason."""
    sc = _two_boards()
    uv = _truth(sc)
    first1 = sc.boards[1]["first_corner_id"]
    m = CameraModel(sc, eop0=sc.eop, iop0=sc.iop)
    pred = m.predict(sc.ids, uv)
    fp = pred.footprints
    # which corners of board 0 lie under board 1, from the geometry alone: its image's bounds
    b1 = fp.object_hull(1)
    under = [i for i in sc.ids[:first1] if b1[:, 0].min() - 30 < uv[i, 0]]
    det = Detections(list(sc.ids), uv.copy())
    missing = [i for i in sc.ids[:first1] if i not in under][0]
    det.ids.remove(missing)
    det.uv = uv[det.ids]
    det.missing = [missing]
    out = explain_charuco(det, sc.ids, pred, (H, W))
    hidden = {i for i, why in out.excluded.items() if "hidden by board 1" in why}
    assert hidden and hidden <= set(under)
    assert not hidden & set(out.ids)
    assert all(i in out.ids for i in sc.ids[first1:])                  # board 1 is in front of everything
    assert out.reasons[missing].startswith("not returned by OpenCV's CharucoDetector")
    groups = [out.ids, list(out.excluded), out.missing]
    assert sorted(i for g in groups for i in g) == sorted(sc.ids)
    assert boards.corner_count(sc.boards[0]) == first1
