"""dltlab.detect.aruco on synthetic markers warped by known homographies.

The markers are rendered exactly (area coverage of every warped cell, detect_synthetic),
black square of 6 cells (DICT_4X4_250, border 1), one white quiet-zone cell, black
background; ``blur`` 0.5 px is a symmetric Gaussian standing in for a renderer's pixel
filter.
"""

import cv2
import numpy as np
import pytest
from detect_synthetic import DICTIONARY, apply_h, finish, marker_image, polygon_coverage, random_homography

from dltlab.detect import detect_aruco
from dltlab.detect.aruco import marker_centre_ecc, refine_marker_corners
from dltlab.errors import InputError

CELLS = 6                     # DICT_4X4_250: 4 bits + a border cell each side
SHAPE = (220, 220)
DICT = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY))


def _one_marker(rng, blur, sizes=(60, 150), perspective=0.06):
    size = rng.uniform(*sizes)
    H = random_homography(rng, (110 + rng.uniform(-2, 2), 110 + rng.uniform(-2, 2)), size, CELLS, perspective)
    mid = int(rng.integers(0, 250))
    img, centres, corners = marker_image(SHAPE, [(mid, H)], blur=blur)
    return img, mid, centres[0], corners[0]


def refine_errors(seed, blur, plain, cases=8):
    """Largest corner error (px) of refine_marker_corners from corners with 0.5 px noise."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(cases):
        if plain:
            # a plain black square in a white frame one cell wide, on black
            H = random_homography(rng, (110 + rng.uniform(-2, 2), 110 + rng.uniform(-2, 2)),
                                  rng.uniform(40, 150), CELLS, 0.06)
            def q(a, b, H=H):
                return apply_h(H, [[a, a], [b, a], [b, b], [a, b]])

            img = finish(polygon_coverage(SHAPE, q(-1, CELLS + 1)) - polygon_coverage(SHAPE, q(0, CELLS)), blur)
            corners = q(0, CELLS)
        else:
            img, _, _, corners = _one_marker(rng, blur)
        got = refine_marker_corners(img, corners + rng.normal(0, 0.5, (4, 2)), CELLS)
        assert got is not None
        out.append(np.abs(got - corners).max())
    return np.array(out)


@pytest.mark.parametrize("plain", [True, False], ids=["square", "marker"])
@pytest.mark.parametrize("blur", [0.0, 0.5])
def test_refined_corners_are_the_true_corners(plain, blur):
    err = refine_errors(51 + int(10 * blur) + plain, blur, plain)
    # Measured over 40 random cases each: <= 0.010 px sharp, <= 0.015 px blurred (plain
    # squares), <= 0.009 / 0.006 px (markers); these 8 cases <= 0.010 px. Starting
    # corners are 0.5 px off (the raw OpenCV corners are off by 0.4..1 px).
    np.testing.assert_array_less(err, 0.02)


def test_refine_gives_up_on_a_marker_too_small():
    rng = np.random.default_rng(53)
    H = random_homography(rng, (30, 30), 7.0, CELLS, 0.0)          # edges < MIN_EDGE_PX = 8
    img, _, corners = marker_image((60, 60), [(3, H)])
    assert refine_marker_corners(img, corners[0], CELLS) is None


def ecc_errors(seed, blur, sizes, cases=8):
    """Centre errors (px) of marker_centre_ecc from the true corners + 0.5 px noise."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(cases):
        img, mid, centre, corners = _one_marker(rng, blur, sizes)
        got = marker_centre_ecc(img, DICT, mid, corners + rng.normal(0, 0.5, (4, 2)), CELLS)
        assert got is not None
        out.append(np.linalg.norm(got - centre))
    return np.array(out)


def test_whole_pattern_alignment_converges_to_the_true_centre():
    err = ecc_errors(66, 0.5, (60, 150))
    # Measured over 80 random 60..150 px markers (blur 0.5): median 0.006 px, max 0.018
    # px; in the 4-marker fields below (started from the edge-fitted corners) max 0.042
    # px over 158 markers. The error depends on the sub-pixel phase, not on the start:
    # ECC started at the true corners ends at the same place. Without the alignment (the
    # mean of the noisy corners) the error is 1.3..3.8 px here. Sharp (unblurred) markers are
    # worse: up to 0.05 px at 60..90 px and 0.33 px at 100..150 px, see the report that
    # came with these tests; they are not asserted here.
    np.testing.assert_array_less(err, 0.05)


SPOTS = [(100, 100), (300, 100), (100, 300), (300, 300)]


def _field(rng, ids, blur=0.5):
    """Markers ``ids`` (60..100 px) at the four spots of a 400 x 400 image."""
    markers = [(i, random_homography(rng, np.array(s, float) + rng.uniform(-5, 5, 2),
                                     rng.uniform(60, 100), CELLS, 0.06))
               for i, s in zip(ids, SPOTS)]
    img, centres, _ = marker_image((400, 400), markers, blur=blur)
    return img, centres


def detect_errors(seed):
    rng = np.random.default_rng(seed)
    ids = [int(i) for i in rng.choice(240, 4, replace=False)]
    absent = 245
    img, centres = _field(rng, ids)
    det = detect_aruco(img, DICTIONARY, [absent] + ids)
    return det, ids, absent, centres


@pytest.mark.parametrize("seed", [71, 72, 76])
def test_detect_aruco_finds_every_marker_at_its_centre(seed):
    det, ids, absent, centres = detect_errors(seed)
    assert det.ids == ids                   # the expected list's order, the absent one left out
    assert det.missing == [absent]
    assert det.duplicated == [] and det.ambiguous == []
    # ECC's phase-dependent error (test above): measured <= 0.012 px on these three
    # fields, <= 0.042 px over 40 random fields (158 markers)
    np.testing.assert_array_less(np.linalg.norm(det.uv - centres, axis=1), 0.05)


@pytest.mark.parametrize("seed", [74, 75])
def test_detect_aruco_an_id_at_two_places_is_duplicated(seed):
    rng = np.random.default_rng(seed)
    twice, other, stray = (int(i) for i in rng.choice(240, 3, replace=False))
    absent = 245
    img, centres = _field(rng, [twice, other, twice, stray])
    det = detect_aruco(img, DICTIONARY, [twice, absent, other])
    assert det.duplicated == [twice]
    assert det.missing == [absent]            # the duplicated id is not also missing
    assert det.ids == [other]
    np.testing.assert_array_less(np.linalg.norm(det.uv - centres[1], axis=1), 0.05)
    assert f"ids not in the scene ignored: [{stray}]" in det.notes


def test_detect_aruco_unknown_dictionary():
    with pytest.raises(InputError, match="DICT_NOPE"):
        detect_aruco(np.zeros((50, 50), np.float32), "DICT_NOPE", [1])
