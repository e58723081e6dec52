"""ArUco detection with a camera model's prediction (``dltlab check``'s path): upscaled crops
around the predicted markers the first pass missed, misread ids ignored where the camera
does not put them, and the markers that cannot be seen excluded with their reason."""

import numpy as np
from detect_synthetic import DICTIONARY, KnownCamera, marker_image, oblique_homography

from dltlab.detect import detect_aruco
from dltlab.detect.aruco import MIN_DECODED_SIDE_PX


def _markers(rng, ids, side, shape, tilt=0.0, spacing=160):
    """Markers ``ids`` of ``side`` px (at their narrowest) on a grid of ``spacing`` px."""
    H, W = shape
    cols = (W - spacing) // spacing
    out = []
    for k, i in enumerate(ids):
        r, c = divmod(k, cols)
        centre = np.array([spacing * (c + 1), spacing * (r + 1)]) + rng.uniform(-0.5, 0.5, 2)
        out.append((i, oblique_homography(centre, side, np.radians(rng.uniform(-5, 5)), tilt)))
    return out


def test_small_markers_are_found_in_upscaled_crops_around_their_predictions():
    """14 px markers in a 1920 x 1280 frame lie below the first pass's perimeter limit
    (0.03 of 1920 px: 57.6 px), so without a prediction none is found; with one (to 3 px),
    every one is, at its centre."""
    rng = np.random.default_rng(3)
    ids = [int(i) for i in rng.choice(250, 10, replace=False)]
    img, centres, _ = marker_image((1280, 1920), _markers(rng, ids, 14.0, (1280, 1920)), blur=0.5)
    assert detect_aruco(img, DICTIONARY, ids).ids == []
    guess = centres + rng.uniform(-2, 2, centres.shape)
    det = detect_aruco(img, DICTIONARY, ids, KnownCamera(guess, 3.0, 7.0))
    assert det.ids == ids and det.missing == [] and det.excluded == {}
    # a 14 px marker has 2.3 px per cell: its centre is good to a few hundredths
    np.testing.assert_array_less(np.linalg.norm(det.uv - centres, axis=1), 0.1)


def test_an_id_read_where_the_camera_does_not_put_it_is_ignored():
    """The camera puts ids[0] where ids[1] is: its own marker (elsewhere) is taken for a
    misread, and the crop at its predicted place holds only ids[1]: it is missing."""
    rng = np.random.default_rng(5)
    ids = [int(i) for i in rng.choice(240, 4, replace=False)]
    img, centres, _ = marker_image((480, 640), _markers(rng, ids, 60.0, (480, 640)), blur=0.5)
    guess = centres.copy()
    guess[0] = centres[1] + [4.0, 0.0]
    det = detect_aruco(img, DICTIONARY, ids, KnownCamera(guess, 5.0, 30.0))
    assert det.ids == ids[1:]
    assert det.missing == [ids[0]]
    assert f"ids read where the camera does not put them, ignored there: [{ids[0]}]" in det.notes


def test_an_id_at_two_places_is_the_one_the_camera_predicts():
    """Without a model an id seen at two places is dropped as duplicated
    (test_aruco_synthetic.py); with one, the copy near the prediction is kept."""
    rng = np.random.default_rng(6)
    twice, other = (int(i) for i in rng.choice(240, 2, replace=False))
    img, centres, _ = marker_image((480, 640), _markers(rng, [twice, other, twice], 60.0, (480, 640)), blur=0.5)
    assert detect_aruco(img, DICTIONARY, [twice, other]).duplicated == [twice]
    det = detect_aruco(img, DICTIONARY, [twice, other], KnownCamera(centres[:2] + 1.0, 5.0, 30.0))
    assert det.duplicated == [] and det.ids == [twice, other]
    np.testing.assert_array_less(np.linalg.norm(det.uv - centres[:2], axis=1), 0.05)


def test_markers_that_cannot_be_seen_are_excluded_with_their_reason():
    """A marker predicted outside the frame, one cut by its edge, one behind the camera and
    one too narrow to decode are excluded, each with its reason; an unfound marker that
    could have been seen is missing."""
    rng = np.random.default_rng(7)
    small, seen, absent, outside, cut, behind = (int(i) for i in rng.choice(240, 6, replace=False))
    markers = _markers(rng, [small, seen], 60.0, (480, 640))
    markers[0] = (small, oblique_homography([160.0, 160.0], 6.0, 0.0))
    img, centres, _ = marker_image((480, 640), markers, blur=0.5)
    uv = [centres[0], centres[1], [400.0, 300.0], [-200.0, 100.0], [630.0, 100.0], [np.nan, np.nan]]
    minor = np.array([3.0, 30.0, 30.0, 30.0, 30.0, 30.0])
    det = detect_aruco(img, DICTIONARY, [small, seen, absent, outside, cut, behind],
                       KnownCamera(uv, 3.0, np.maximum(minor, 30.0), minor))
    assert det.ids == [seen]
    assert det.missing == [absent]
    assert det.excluded[outside] == "outside the frame"
    assert det.excluded[cut] == "cut by the frame edge"
    assert det.excluded[behind] == "not imaged (behind the camera, or beyond the lens's fold)"
    assert det.excluded[small].startswith("too small to decode: 6.0 px across at its narrowest")
    assert f"{MIN_DECODED_SIDE_PX:g} px" in det.excluded[small]


def _crowd(rng, spacing_sides, side=36.0):
    """5 x 7 markers ``spacing_sides`` sides apart, each tilted up to 30 degrees (its image up
    to 1.15 sides long) and rotated up to 8 degrees."""
    ms = []
    for r in range(5):
        for c in range(7):
            centre = 60 + spacing_sides * side * np.array([c, r]) + rng.uniform(-0.5, 0.5, 2)
            ms.append((r * 7 + c, oblique_homography(centre, side * rng.uniform(0.93, 1.07),
                                                     np.radians(rng.uniform(-8, 8)), np.radians(rng.uniform(0, 30)))))
    shape = (int(120 + 4 * spacing_sides * side), int(120 + 6 * spacing_sides * side))
    img, centres, _ = marker_image(shape, ms, blur=0.6)
    return img, [m for m, _ in ms], centres


def test_neighbours_in_the_window_are_masked_from_their_edge_fitted_corners():
    """1.6 sides apart a neighbour's quiet zone lies in a marker's alignment window. Masked
    where OpenCV's corners put it, the centres were off by up to 0.19 px (0.085 px RMS);
    placed from the edge-fitted corners, every one is within a few hundredths."""
    rng = np.random.default_rng(2)
    img, ids, centres = _crowd(rng, 1.6)
    det = detect_aruco(img, DICTIONARY, ids, KnownCamera(centres + 1.0, 3.0, 18.0))
    assert det.ids == ids
    assert any("neighbours masked" in n for n in det.notes)
    np.testing.assert_array_less(np.linalg.norm(det.uv - centres, axis=1), 0.03)


def test_markers_whose_quiet_zones_overlap_a_square_are_excluded():
    """1.3 sides apart some quiet zones overlap a neighbour's square (as when one marker hides
    part of another): both are excluded with that reason, and so is a marker whose fitted
    edges a neighbour bends; the rest are kept."""
    rng = np.random.default_rng(2)
    img, ids, centres = _crowd(rng, 1.3)
    det = detect_aruco(img, DICTIONARY, ids, KnownCamera(centres + 1.0, 3.0, 18.0))
    reasons = list(det.excluded.values())
    assert any("quiet zone overlaps its square (one hides part of the other)" in r for r in reasons)
    assert any(r.startswith("its edges are not straight") for r in reasons)
    assert len(det.ids) + len(det.excluded) == len(ids) and len(det.ids) >= 10
