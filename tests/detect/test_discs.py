"""dltlab.detect.discs: detect_discs(img, ids, model) is the image's bright components
matched to the targets through the model (``correspondence``, whose rules have their own
tests); here: what it returns, and that the image's threshold and frame edge reach it."""

import numpy as np
from detect_plan import (
    PlanModel,
    assert_partition,
    jittered_grid,
    matched_errors,
    plan_homography,
    render,
    rough_transform,
    target_ids,
)
from detect_synthetic import add_disc, finish

from dltlab.detect import Detections, detect_discs
from dltlab.detect.blobs import THRESHOLD, find_components
from dltlab.detect.correspondence import Prediction, correspond

SHAPE = (300, 400)
R = 4.0


def _scene(rng, shift=(1.0, 1.5)):
    """A jittered grid of r = 4 px discs and the rough model of it (the first prediction
    off by 1-1.5 spacings: the coarse alignment is needed)."""
    truth, spacing = jittered_grid(rng, SHAPE, n_range=(30, 80), margin=30, min_spacing=30)
    ids = target_ids(len(truth))
    A = rough_transform(rng, (SHAPE[1] / 2, SHAPE[0] / 2), spacing, shift=shift)
    model = PlanModel.rough(truth, ids, R, plan_homography(rng, SHAPE), A)
    return truth, ids, model


def test_detect_discs_returns_the_detections_and_the_last_prediction():
    rng = np.random.default_rng(31)
    for _ in range(3):
        truth, ids, model = _scene(rng)
        img = render(SHAPE, [(x, y, R) for x, y in truth])
        det, pred = detect_discs(img, ids, model)
        assert isinstance(det, Detections) and isinstance(pred, Prediction)
        assert det.ids == ids
        assert det.missing == det.ambiguous == det.duplicated == [] and det.excluded == {}
        # the sampling of a box-filtered r = 4 px disc: <= 0.008 px measured (test_blobs)
        np.testing.assert_array_less(matched_errors(det, ids, truth), 0.01)
        assert det.notes[0] == f"{len(truth)} bright components (0 at the frame edge)"
        assert any(n.startswith("coarse 2-D alignment") for n in det.notes)
        assert det.notes[-1] == f"matched by {pred.source}"
        assert det.blobs.shape == (len(truth), 2)
        # the last Prediction is the model's last refit, from every match
        assert pred.source == f"the homography of {len(ids)} matches"
        assert model.calls[0] == 0 and model.calls[-1] == len(ids)
        np.testing.assert_array_less(np.linalg.norm(pred.uv - truth, axis=1), 0.01)
        assert (pred.err_px < 0.6).all()
        assert_partition(det, ids)


def test_detect_discs_is_correspond_on_the_images_components():
    rng = np.random.default_rng(32)
    truth, ids, model = _scene(rng)
    img = render(SHAPE, [(x, y, R) for x, y in truth[1:]])       # one target without a disc
    det, pred = detect_discs(img, ids, model)
    ref, ref_pred = correspond(find_components(img), ids, model, img.shape)
    assert det.ids == ref.ids and det.missing == ref.missing == [ids[0]]
    np.testing.assert_array_equal(det.uv, ref.uv)
    np.testing.assert_array_equal(pred.uv, ref_pred.uv)
    assert det.notes == ref.notes and det.excluded == ref.excluded


def test_the_threshold_reaches_the_components():
    """A dim disc (0.2 of white, below the default threshold of 0.25) is no component at
    the default threshold, so its target is missing; at 0.1 it is found and matched."""
    rng = np.random.default_rng(33)
    assert THRESHOLD == 0.25
    truth, ids, model = _scene(rng)
    k = len(truth) // 2
    img = np.zeros(SHAPE)
    for m, (x, y) in enumerate(truth):
        add_disc(img, x, y, R, value=0.2 if m == k else 1.0)
    img = finish(img, 0.5)
    det, _ = detect_discs(img, ids, model)
    assert det.missing == [ids[k]] and ids[k] not in det.ids
    det, _ = detect_discs(img, ids, model, threshold=0.1)
    assert det.ids == ids
    np.testing.assert_array_less(matched_errors(det, ids, truth), 0.01)


def test_a_disc_cut_by_the_frame_edge_is_reported_never_used():
    rng = np.random.default_rng(34)
    truth, ids, model = _scene(rng)
    cut = np.array([[1.0, SHAPE[0] / 2]])                         # centre 1.5 px inside the frame
    truth = np.vstack([truth, cut])
    ids = target_ids(len(truth))
    model = PlanModel.rough(truth, ids, R, plan_homography(rng, SHAPE),
                            rough_transform(rng, (SHAPE[1] / 2, SHAPE[0] / 2), 30.0))
    img = render(SHAPE, [(x, y, R) for x, y in truth])
    det, pred = detect_discs(img, ids, model)
    assert det.notes[0] == f"{len(truth)} bright components (1 at the frame edge)"
    assert det.blobs.shape == (len(truth), 2)                    # the cut one is listed ...
    assert ids[-1] not in det.ids                                # ... never matched
    assert det.excluded == {ids[-1]: "cut by the frame edge"}
    assert det.ids == ids[:-1]
    np.testing.assert_array_less(matched_errors(det, ids, truth), 0.01)
    assert_partition(det, ids)


def test_too_few_discs_return_without_a_refit():
    rng = np.random.default_rng(35)
    truth, ids, model = _scene(rng, shift=(0.05, 0.1))
    img = render(SHAPE, [(x, y, R) for x, y in truth[:2]])
    det, pred = detect_discs(img, ids, model)
    assert len(det.ids) < model.min_matches
    assert model.calls == [0]
    assert any("too few to refit" in n for n in det.notes), det.notes
    det, _ = detect_discs(np.zeros(SHAPE, np.float32), ids, model)  # a black image
    assert det.ids == [] and det.notes[0] == "0 bright components (0 at the frame edge)"
