"""dltlab.detect.matching: blobs to targets by predicted position; nothing is guessed."""

import numpy as np
import pytest
from detect_synthetic import disc_image

from dltlab.detect.blobs import find_blobs
from dltlab.detect.matching import GATE_SPACING_FACTOR, LONE_TARGET_GATE_PX, match_by_prediction, spacing_gate


def _grid(rng, nx=6, ny=5, spacing=30.0, jitter=3.0, origin=(20.0, 20.0)):
    """Target pixels on a jittered grid: the smallest spacing is >= spacing - 2 jitter."""
    gx, gy = np.meshgrid(np.arange(nx), np.arange(ny))
    pts = np.column_stack([gx.ravel(), gy.ravel()]) * spacing + np.asarray(origin)
    return pts + rng.uniform(-jitter, jitter, pts.shape)


def _ids(n):
    return [f"P{k:02d}" for k in range(n)]


def _errors(rng, n, max_norm):
    """n random 2-D errors of norm <= max_norm (uniform in direction and length)."""
    a = rng.uniform(-np.pi, np.pi, n)
    r = rng.uniform(0, max_norm, n)
    return np.column_stack([np.cos(a), np.sin(a)]) * r[:, None]


def assert_partition(det, ids):
    """Every id is matched, missing, ambiguous or duplicated, exactly one of these: an id
    that is not matched has no pixel (nothing is guessed)."""
    groups = [list(det.ids), list(det.missing), list(det.ambiguous), list(det.duplicated)]
    flat = [i for g in groups for i in g]
    assert sorted(flat) == sorted(ids), groups
    assert det.uv.shape == (len(det.ids), 2)
    assert list(det.ids) == [i for i in ids if i in det.ids]     # the scene's order


def test_spacing_gate_is_the_factor_times_the_smallest_spacing():
    rng = np.random.default_rng(7)
    assert GATE_SPACING_FACTOR == 0.4
    for _ in range(20):
        p = rng.uniform(0, 500, (int(rng.integers(2, 40)), 2))
        dmin = min(np.linalg.norm(p[i] - p[j]) for i in range(len(p)) for j in range(i + 1, len(p)))
        assert spacing_gate(p) == pytest.approx(0.4 * dmin, rel=1e-12)
    assert spacing_gate([[3.0, 4.0]]) == LONE_TARGET_GATE_PX


def test_predictions_with_small_errors_take_the_right_blobs():
    rng = np.random.default_rng(11)
    for _ in range(20):
        truth = _grid(rng)
        ids = _ids(len(truth))
        blobs = truth + rng.normal(0, 0.1, truth.shape)           # detection noise
        predicted = truth + _errors(rng, len(truth), 5.0)         # < gate (>= 0.4 x 23 px) - 0.5
        far = rng.uniform(-200, -100, (3, 2))                     # strays far outside every gate
        allb = np.vstack([blobs, far])
        perm = rng.permutation(len(allb))                         # blobs in no particular order
        det = match_by_prediction(allb[perm], ids, predicted)
        assert det.ids == ids
        np.testing.assert_array_equal(det.uv, blobs)
        assert det.missing == det.ambiguous == det.duplicated == []
        assert det.unmatched_blobs == 3
        assert_partition(det, ids)


def test_a_prediction_with_no_blob_is_missing():
    rng = np.random.default_rng(12)
    for _ in range(20):
        truth = _grid(rng)
        ids = _ids(len(truth))
        gone = sorted(rng.choice(len(truth), 3, replace=False).tolist())
        keep = [k for k in range(len(truth)) if k not in gone]
        predicted = truth + _errors(rng, len(truth), 5.0)
        det = match_by_prediction(truth[keep], ids, predicted)
        assert det.missing == [ids[k] for k in gone]
        assert det.ids == [ids[k] for k in keep]
        np.testing.assert_array_equal(det.uv, truth[keep])
        assert det.unmatched_blobs == 0
        assert_partition(det, ids)


def test_two_blobs_in_one_gate_are_ambiguous_and_not_guessed():
    rng = np.random.default_rng(13)
    for _ in range(20):
        truth = _grid(rng)
        ids = _ids(len(truth))
        predicted = truth + _errors(rng, len(truth), 2.0)
        gate = spacing_gate(predicted)
        k = int(rng.integers(len(truth)))
        # a second blob inside k's gate, but nearer to its prediction than the true one
        # would not make it right either: two candidates, no choice
        extra = predicted[k] + _errors(rng, 1, 0.9 * gate)[0]
        det = match_by_prediction(np.vstack([truth, extra]), ids, predicted)
        assert det.ambiguous == [ids[k]]
        assert ids[k] not in det.ids
        assert det.ids == [i for j, i in enumerate(ids) if j != k]
        assert det.unmatched_blobs == 2          # k's two candidates
        assert_partition(det, ids)


def test_one_blob_claimed_by_two_predictions_is_duplicated_for_both():
    rng = np.random.default_rng(14)
    for _ in range(20):
        truth = _grid(rng)
        ids = _ids(len(truth))
        k = int(rng.integers(len(truth)))
        predicted = truth + _errors(rng, len(truth), 1.0)
        # The spacing gate cannot hold a blob of two predictions (0.4 < 0.5); an explicit
        # gate can: a prediction j placed 6 px from k, k's blob between them, j's own
        # blob gone.
        j = (k + 1) % len(truth)
        a = rng.uniform(-np.pi, np.pi)
        predicted[j] = truth[k] + 6.0 * np.array([np.cos(a), np.sin(a)])
        keep = [m for m in range(len(truth)) if m != j]
        det = match_by_prediction(truth[keep], ids, predicted, gate=7.0)
        assert sorted(det.duplicated) == sorted([ids[k], ids[j]])
        assert ids[k] not in det.ids and ids[j] not in det.ids
        assert det.missing == det.ambiguous == []
        assert det.unmatched_blobs == 1          # k's blob: claimed twice, given to neither
        others = [m for m in range(len(truth)) if m not in (j, k)]
        assert det.ids == [ids[m] for m in others]
        np.testing.assert_array_equal(det.uv, truth[others])
        assert_partition(det, ids)


def test_no_blobs_all_missing():
    ids = _ids(4)
    det = match_by_prediction(np.zeros((0, 2)), ids, np.arange(8.0).reshape(4, 2) * 10)
    assert det.missing == ids and det.ids == [] and det.uv.shape == (0, 2)


def test_matching_the_blobs_of_a_synthetic_image():
    """find_blobs then match_by_prediction: a field of discs, two targets without a disc
    and one with a second, smaller disc beside it."""
    rng = np.random.default_rng(15)
    for _ in range(3):
        truth = _grid(rng, nx=5, ny=5, spacing=40.0, jitter=2.0, origin=(20.0, 20.0))
        ids = _ids(len(truth))
        gone = sorted(rng.choice(len(truth), 2, replace=False).tolist())
        k = int(rng.choice([m for m in range(len(truth)) if m not in gone]))
        discs = [(x, y, rng.uniform(3, 5)) for m, (x, y) in enumerate(truth) if m not in gone]
        a = rng.uniform(-np.pi, np.pi)
        extra = truth[k] + 11.0 * np.array([np.cos(a), np.sin(a)])
        discs.append((*extra, 2.0))
        img = disc_image((200, 200), discs, blur=0.5)
        blobs, _ = find_blobs(img)
        assert len(blobs) == len(discs)
        predicted = truth + _errors(rng, len(truth), 1.5)      # gate >= 0.4 x 33 px > 11 + 1.5
        det = match_by_prediction(blobs, ids, predicted)
        assert det.missing == [ids[m] for m in gone]
        assert det.ambiguous == [ids[k]]
        good = [m for m in range(len(truth)) if m not in gone and m != k]
        assert det.ids == [ids[m] for m in good]
        # same bound and reason as test_blobs: the sampling of a box-filtered disc
        np.testing.assert_array_less(np.linalg.norm(det.uv - truth[good], axis=1), 0.01)
        assert det.unmatched_blobs == 2
        assert_partition(det, ids)
