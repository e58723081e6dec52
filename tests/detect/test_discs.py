"""dltlab.detect.discs: two-pass matching, the second from re-predicted positions."""

import cv2
import numpy as np
from detect_synthetic import apply_h, disc_image

from dltlab.detect import detect_discs
from dltlab.detect.discs import MIN_MATCHES_FOR_SECOND_PASS

SHAPE = (240, 240)


def _scene(rng):
    """A 5 x 5 grid of targets on a plane (40 mm apart) seen through a homography with
    mild perspective; the first-pass predictions come from a perturbed homography (errors
    of a few px). One target (``k``) has a stray small disc 12 px away, on the side its
    first-pass prediction errs to, so that both are in the first (0.4 x spacing) gate but
    the stray is outside the second pass's 10 px gate."""
    g = np.arange(5) * 40.0
    plane = np.array([(x, y) for y in g for x in g])
    src = np.array([[0, 0], [160, 0], [160, 160], [0, 160]], np.float64)
    dst = src + 40 + rng.uniform(-6, 6, (4, 2))
    H_true = cv2.getPerspectiveTransform(src.astype(np.float32), dst.astype(np.float32)).astype(float)
    H_guess = cv2.getPerspectiveTransform(src.astype(np.float32),
                                          (dst + rng.uniform(-3, 3, (4, 2))).astype(np.float32)).astype(float)
    truth = apply_h(H_true, plane)
    first = apply_h(H_guess, plane)
    err = np.linalg.norm(first - truth, axis=1)
    k = int(np.argmax(err))                  # the target whose first prediction is furthest off
    u = (first[k] - truth[k]) / err[k]
    stray = truth[k] + 12.0 * u
    discs = [(x, y, 4.0) for x, y in truth] + [(*stray, 2.5)]
    img = disc_image(SHAPE, discs, blur=0.5)
    ids = [f"D{i:02d}" for i in range(len(plane))]
    return img, ids, plane, truth, first, k


def _dlt_refine(plane, ids, calls):
    """The re-prediction a caller would pass: a plane-to-image homography fitted to the
    first matches (the planar form of the DLT), applied to every target."""
    where = {i: p for i, p in zip(ids, plane)}

    def refine(det):
        calls.append(det)
        src = np.array([where[i] for i in det.ids], np.float64)
        H, _ = cv2.findHomography(src, det.uv, 0)
        return apply_h(H, plane)
    return refine


def test_the_second_pass_resolves_what_the_first_cannot():
    rng = np.random.default_rng(31)
    for _ in range(4):
        img, ids, plane, truth, first, k = _scene(rng)
        calls = []
        det = detect_discs(img, ids, first, refine=_dlt_refine(plane, ids, calls))
        assert len(calls) == 1
        first_det = calls[0]
        assert ids[k] in first_det.ambiguous          # the stray shares k's first gate
        assert len(first_det.ids) >= MIN_MATCHES_FOR_SECOND_PASS
        assert "second pass: re-predicted from the first matches' DLT" in det.notes
        assert f"{len(truth) + 1} bright components" in det.notes
        assert det.ids == ids
        assert det.missing == det.ambiguous == det.duplicated == []
        assert det.unmatched_blobs == 1              # the stray
        # the sampling of a box-filtered r = 4 px disc: <= 0.004 px measured (test_blobs)
        np.testing.assert_array_less(np.linalg.norm(det.uv - truth, axis=1), 0.01)


def test_without_a_second_pass_the_ambiguity_stays():
    rng = np.random.default_rng(31)
    img, ids, plane, truth, first, k = _scene(rng)
    det = detect_discs(img, ids, first)
    assert det.ambiguous == [ids[k]]
    assert not any(n.startswith("second pass") for n in det.notes)
    # refine answering None keeps the first pass
    det = detect_discs(img, ids, first, refine=lambda d: None)
    assert det.ambiguous == [ids[k]]
    assert not any(n.startswith("second pass") for n in det.notes)


def test_no_second_pass_from_fewer_than_six_matches():
    rng = np.random.default_rng(32)
    img, ids, plane, truth, first, k = _scene(rng)
    few = list(range(MIN_MATCHES_FOR_SECOND_PASS - 1))
    img = disc_image(SHAPE, [(*truth[m], 4.0) for m in few], blur=0.5)
    calls = []
    det = detect_discs(img, ids, first, refine=_dlt_refine(plane, ids, calls))
    assert calls == []
    assert det.ids == [ids[m] for m in few]
    assert det.missing == [i for m, i in enumerate(ids) if m not in few]
    assert not any(n.startswith("second pass") for n in det.notes)
