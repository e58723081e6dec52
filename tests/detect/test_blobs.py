"""dltlab.detect.blobs on synthetic discs with known sub-pixel centres."""

import numpy as np
import pytest
from detect_synthetic import add_disc, finish

from dltlab.detect import blobs
from dltlab.detect.blobs import find_blobs

SHAPE = (200, 200)


def _field(rng, blur):
    """A 4 x 4 grid of discs (radius 3..10 px) at random sub-pixel centres, 45 px apart
    (+- 5 px), so that every gap is >= 15 px. Returns the image, the true centres and, for
    each disc, the intensity-weighted centroid of the whole rendered (and blurred) disc
    over the whole image (float64)."""
    img = np.zeros(SHAPE)
    truth, whole = [], []
    yy, xx = np.mgrid[:SHAPE[0], :SHAPE[1]]
    for gy in (30, 75, 120, 165):
        for gx in (30, 75, 120, 165):
            cx, cy = gx + rng.uniform(-5, 5), gy + rng.uniform(-5, 5)
            r = rng.uniform(3, 10)
            one = np.asarray(finish(add_disc(np.zeros(SHAPE), cx, cy, r), blur), np.float64)
            s = one.sum()
            whole.append(((one * xx).sum() / s, (one * yy).sum() / s))
            truth.append((cx, cy))
            img += one
    return img.astype(np.float32), np.array(truth), np.array(whole)


def _nearest(found, ref):
    d = np.linalg.norm(found[:, None] - ref[None], axis=-1)
    return found[d.argmin(axis=0)], d.min(axis=0)


@pytest.mark.parametrize("blur", [0.0, 0.5])
def test_centroids_of_random_discs_are_their_true_centres(blur):
    rng = np.random.default_rng(101 + int(10 * blur))
    for _ in range(3):
        img, truth, whole = _field(rng, blur)
        found, areas = find_blobs(img)
        assert found.shape == (16, 2) and areas.shape == (16,)
        got, _ = _nearest(found, truth)
        # The ring takes in the whole anti-aliased (and blurred) rim: the centroid is that
        # of the whole disc. What is left out is the sigma-0.5 Gaussian's tail beyond the
        # 2-px ring, measured <= 1.5e-5 px (float32 storage: ~1e-6). With RING_PX = 1 the
        # blurred discs are off by up to 5e-3 px, with RING_PX = 0 by up to 0.08 px.
        np.testing.assert_array_less(np.linalg.norm(got - whole, axis=1), 1e-4)
        # The whole disc's centroid is the true centre up to the aliasing of sampling a
        # box-filtered disc at pixel centres: measured <= 0.008 px for r = 3..5 px over a
        # scan of sub-pixel phases, <= 0.0035 px for r >= 5 px. With RING_PX = 0 the
        # error is up to 0.05..0.08 px.
        np.testing.assert_array_less(np.linalg.norm(got - truth, axis=1), 0.01)


def test_the_ring_is_what_takes_in_the_rim(monkeypatch):
    """The same field without the ring loses the rim below the threshold: the bounds of the
    test above are tight enough to see it."""
    rng = np.random.default_rng(101)
    img, truth, _ = _field(rng, 0.0)
    monkeypatch.setattr(blobs, "RING_PX", 0)
    got, _ = _nearest(find_blobs(img)[0], truth)
    assert np.linalg.norm(got - truth, axis=1).max() > 0.02


@pytest.mark.parametrize("side", ["left", "right", "top", "bottom"])
def test_a_disc_cut_by_the_frame_edge_is_rejected(side):
    """A disc whose core (pixels above the threshold) reaches pixel 1 (or W - 2) from the
    frame edge is rejected; one whose core stops at pixel 2 (W - 3) is kept. The kept
    inner disc shows that the rejection is of that disc only."""
    rng = np.random.default_rng({"left": 1, "right": 2, "top": 3, "bottom": 4}[side])
    H = W = 80
    for _ in range(4):
        r = rng.uniform(3, 8)
        along = rng.uniform(20, 60)
        inner = (40.0 + rng.uniform(-0.5, 0.5), 40.0 + rng.uniform(-0.5, 0.5))
        for edge_gap, kept in ((1.0, False), (2.0, True), (-2.0, False)):
            # the disc's edge at edge_gap px from pixel 0's centre (or pixel W-1's)
            d = r + edge_gap
            cx, cy = {"left": (d, along), "right": (W - 1 - d, along),
                      "top": (along, d), "bottom": (along, H - 1 - d)}[side]
            img = np.zeros((H, W))
            add_disc(img, cx, cy, r)
            add_disc(img, *inner, 4.0)
            found, _ = find_blobs(img.astype(np.float32))
            near_inner = np.linalg.norm(found - inner, axis=1) < 0.05
            assert near_inner.sum() == 1
            assert len(found) == (2 if kept else 1), (side, r, edge_gap)
            if kept:
                assert np.linalg.norm(found[~near_inner][0] - (cx, cy)) < 0.01


def test_components_smaller_than_min_area_are_ignored():
    img = np.zeros((40, 60), np.float32)
    img[5, 5] = 1.0                 # 1 px
    img[10, 10:13] = 1.0            # 3 px: a bar
    img[20, 20:22] = 1.0            # 3 px: an L
    img[21, 20] = 1.0
    img[30:32, 40:42] = 1.0         # 4 px = MIN_AREA_PX: kept
    assert blobs.MIN_AREA_PX == 4
    found, areas = find_blobs(img)
    assert areas.tolist() == [4]
    np.testing.assert_allclose(found, [[40.5, 30.5]], atol=1e-12)
    # it is the area rule that drops them: with min_area=1 all four are found
    found, areas = find_blobs(img, min_area=1)
    assert sorted(areas.tolist()) == [1, 3, 3, 4]


def test_a_component_below_the_threshold_is_not_a_blob():
    img = np.zeros((40, 40))
    add_disc(img, 20.3, 19.8, 5.0, value=0.2)   # peak 0.2 < THRESHOLD 0.25
    assert len(find_blobs(img.astype(np.float32))[0]) == 0
    assert len(find_blobs(img.astype(np.float32), threshold=0.1)[0]) == 1
