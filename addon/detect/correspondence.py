"""Which blob is which target: correspondence that degrades per target, never globally.

A ``Model`` predicts every target's pixel with a per-target error bound, first from the
approximate camera, then from the matches found so far. Matching grows from the safe
targets outward:

1. **Gates per target.** Target k's gate is its own error bound. A target whose bound is
   more than ``GATE_SPACING_FACTOR`` times the distance to its nearest predicted neighbour
   gets no gate yet (a neighbour's blob may be nearer than its own), so a close pair
   waits for better predictions without holding back anyone else.
2. **Safe matches only.** A target is matched when exactly one blob lies in its gate and
   that blob lies in no other target's gate (``matching.match_by_prediction``).
3. **Coarse alignment when nothing is safe.** When the approximation's error exceeds the
   field's spacing, hardly any target is safe. The predictions are then aligned to the
   blobs by a 2-D similarity (scale, rotation, shift) found by RANSAC over pairs of
   candidate matches; the similarity explains the bulk of a rough camera's error (its
   angles and position), and the parallax it leaves is well under the spacing.
4. **Re-predict, match more, repeat.** The model is refitted to the matches (a robust fit:
   see ``check.observe``) and predicts again with tighter bounds, until the set of matches
   stops changing.
5. **Exclusions.** With the final predictions, a target is excluded, with its reason,
   when its image is cut by the frame edge, when it touches or overlaps another target's
   image (their blobs would be merged, or one would bias the other's centroid), when its
   image is thinner than MIN_SEMI_MINOR_PX (a disc seen nearly edge-on), when its
   blob's area lies outside AREA_RANGE times its predicted ellipse's area (the ellipse's
   semi-axes shrunk or grown by BLUR_PX for the blurred rim), or when the final fit
   rejects it as an outlier (``check.observe``).
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .blobs import RING_PX, Components
from .detections import Detections
from .matching import GATE_SPACING_FACTOR, match_by_prediction, nearest_neighbour_distance
from .occlusion import Footprints, hidden_reason, overlaps

MAX_ROUNDS = 12             # refits at most; a field converges in 3-5
COARSE_MIN_SAFE = 8         # fewer safe first matches than this: align coarsely first
COARSE_PAIRS = 300          # target pairs tried by the coarse RANSAC
COARSE_MAX_CANDIDATES = 60  # a target with more candidate blobs than this is not sampled (30 left none
# to sample on a 186-disc field with the approximation off by 3 deg, 5 % and 2 % at once)
COARSE_MAX_HYPOTHESES = 6000
COARSE_MAX_SCALE = 0.25     # a similarity further from scale 1 than this is no rough camera
COARSE_MAX_ROTATION = np.radians(15.0)
COARSE_INLIER_FRACTION = 0.35  # inlier radius, of the median nearest-neighbour spacing of the blobs
COARSE_MIN_INLIER_PX = 3.0
EDGE_CLEARANCE_PX = RING_PX + 1.0   # a target's image this close to the frame edge may be cut
TOUCH_GAP_PX = 2 * RING_PX + 2.0    # two images closer than this share their rims
AREA_RANGE = (0.6, 1.5)     # a blob's area over its target's predicted area, outside: not that target alone
BLUR_PX = 0.7               # the threshold (a quarter of white) takes in this much of the blurred rim
NOT_IMAGED = "not imaged (behind the camera, or beyond the lens's fold)"
MIN_SEMI_MINOR_PX = 1.0     # a thinner image (a disc seen edge-on) has no reliable centroid, if any blob


@dataclass
class Prediction:
    """Where the model puts every target now, and how far off it may be."""

    uv: np.ndarray          # (N, 2) px; NaN where the target is behind the camera
    err_px: np.ndarray      # (N,) bound on |predicted - true| (px)
    radius_px: np.ndarray   # (N,) the target image's largest radius (px): semi-major axis
    minor_px: np.ndarray    # (N,) the target image's semi-minor axis (px)
    outliers: tuple = ()    # ids the fit behind this prediction rejected
    source: str = ""        # what made it (for the report's notes)
    footprints: Footprints | None = None   # every target's image outline and depth (``occlusion``), if known


class Model:
    """What the correspondence needs from a camera model: ``predict(ids, uv)`` returns a
    Prediction from matches (``ids`` matched at ``uv`` (K, 2); none at first), or None
    when the matches cannot be fitted. ``min_matches`` is the fewest it can refit from."""

    min_matches = 4

    def predict(self, ids, uv) -> Prediction | None:  # pragma: no cover - an interface
        raise NotImplementedError


def gates(pred: Prediction) -> np.ndarray:
    """(N,) per-target gates: the error bound, where it is below GATE_SPACING_FACTOR times
    the distance to the nearest other prediction; NaN (not matched yet) where it is not,
    since there a neighbour's blob may lie nearer than the target's own."""
    nn = nearest_neighbour_distance(pred.uv)
    return np.where(pred.err_px <= GATE_SPACING_FACTOR * nn, pred.err_px, np.nan)


def coarse_similarity(pred_uv, err_px, blobs, rng):
    """A 2-D similarity (2, 3) mapping predictions onto blobs, by RANSAC over pairs of
    candidate matches (a blob inside a target's error bound); None if no hypothesis
    explains more than 4 targets."""
    ok = np.flatnonzero(np.isfinite(pred_uv[:, 0]))
    if len(ok) < 2 or len(blobs) < 2:
        return None
    tree = cKDTree(blobs)
    nn_blob = tree.query(blobs, k=2)[0][:, 1]
    tol = max(COARSE_MIN_INLIER_PX, COARSE_INLIER_FRACTION * float(np.median(nn_blob)))
    cands = {k: tree.query_ball_point(pred_uv[k], err_px[k]) for k in ok}
    pool = [k for k in ok if 0 < len(cands[k]) <= COARSE_MAX_CANDIDATES]
    if len(pool) < 2:
        return None
    extent = np.ptp(pred_uv[ok], axis=0).max()
    best, best_score, tried = None, 4, 0
    for _ in range(COARSE_PAIRS):
        i, j = rng.choice(pool, 2, replace=False)
        p, q = pred_uv[i], pred_uv[j]
        if np.linalg.norm(q - p) < 0.2 * extent:
            continue
        for bi in cands[i]:
            for bj in cands[j]:
                if bi == bj:
                    continue
                S = _similarity(p, q, blobs[bi], blobs[bj])
                if S is None:
                    continue
                moved = pred_uv[ok] @ S[:, :2].T + S[:, 2]
                d, _ = tree.query(moved, distance_upper_bound=tol)
                score = int(np.isfinite(d).sum())
                if score > best_score:
                    best, best_score = S, score
                tried += 1
        if tried > COARSE_MAX_HYPOTHESES:
            break
    return best


def _similarity(p, q, P, Q):
    """The similarity taking p -> P and q -> Q (points (2,)), within the rough-camera
    bounds, else None."""
    a, b = q - p, Q - P
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0 or nb == 0:
        return None
    s = nb / na
    rot = np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b)
    if abs(s - 1) > COARSE_MAX_SCALE or abs(rot) > COARSE_MAX_ROTATION:
        return None
    c, n = s * np.cos(rot), s * np.sin(rot)
    M = np.array([[c, -n], [n, c]])
    return np.column_stack([M, P - M @ p])


def correspond(comps: Components, ids, model: Model, shape, seed=0) -> tuple[Detections, Prediction | None]:
    """Match the components ``comps`` of an image of ``shape`` (H, W) to the targets
    ``ids`` through ``model``. Returns the Detections (with every excluded target and its
    reason) and the last Prediction (the first one, aligned if it was, when the model
    could never be refitted: the overlay draws what the matching had)."""
    rng = np.random.default_rng(seed)
    usable = ~comps.at_edge
    blobs = comps.centroids[usable]
    areas = comps.areas[usable]
    pred = model.predict([], np.zeros((0, 2)))
    notes = [f"{len(comps.centroids)} bright components ({int((~usable).sum())} at the frame edge)"]
    det = match_by_prediction(blobs, ids, pred.uv, gates(pred))
    if len(det.ids) < COARSE_MIN_SAFE:
        S = coarse_similarity(pred.uv, pred.err_px, blobs, rng)
        if S is not None:
            aligned = Prediction(pred.uv @ S[:, :2].T + S[:, 2], np.full(len(ids), _coarse_bound(blobs)),
                                 pred.radius_px, pred.minor_px, source="coarse alignment")
            det2 = match_by_prediction(blobs, ids, aligned.uv, gates(aligned))
            if len(det2.ids) > len(det.ids):
                det, pred = det2, aligned
                notes.append(f"coarse 2-D alignment: {len(det.ids)} safe matches")
    last, refused, rejected = None, False, set()
    for _ in range(MAX_ROUNDS):
        if len(det.ids) < model.min_matches:
            break
        new = model.predict(det.ids, det.uv)
        if new is None:
            refused = True
            break
        last = new
        rejected |= set(new.outliers)
        det_next = match_by_prediction(blobs, ids, new.uv, gates(new))
        det_next = _drop(det_next, set(new.outliers))
        if det_next.ids == det.ids and np.allclose(det_next.uv, det.uv):
            det = det_next
            break
        det = det_next
    det.blobs = comps.centroids
    if last is None:
        why = (f"the camera could not be refitted to the {len(det.ids)} safe matches" if refused else
               f"only {len(det.ids)} safe matches: too few to refit the camera (needs {model.min_matches})")
        det.notes = notes + [why]
        _explain_unmatched(det, blobs, ids, pred)
        return det, pred
    det.notes = notes + [f"matched by {last.source}"]
    # a target some fit rejected and no later round matched: an outlier, not just missing
    det = _drop(det, {i for i in rejected if i not in det.ids and i in det.missing})
    return _exclude(det, blobs, areas, ids, last, shape), last


def _coarse_bound(blobs):
    """The error bound after the coarse alignment: the inlier radius."""
    nn = cKDTree(blobs).query(blobs, k=2)[0][:, 1]
    return max(COARSE_MIN_INLIER_PX, COARSE_INLIER_FRACTION * float(np.median(nn)))


def _drop(det, bad):
    """``det`` without the fit's outliers ``bad``, which are excluded with their reason
    wherever the matching put them (matched, missing, ambiguous or duplicated)."""
    keep = [k for k, i in enumerate(det.ids) if i not in bad]
    det.excluded.update({i: "outlier of the robust fit" for i in bad})
    det.ids = [det.ids[k] for k in keep]
    det.uv = det.uv[keep].reshape(-1, 2)
    for group in (det.missing, det.ambiguous, det.duplicated):
        group[:] = [i for i in group if i not in bad]
    return det


def _exclude(det, blobs, areas, ids, pred, shape):
    """The geometric exclusions (module docstring, 5), with the final predictions."""
    H, W = shape
    index = {pid: k for k, pid in enumerate(ids)}
    uv, r = pred.uv, pred.radius_px
    reasons = {}
    for k, pid in enumerate(ids):
        if not np.isfinite(uv[k, 0]):
            reasons[pid] = NOT_IMAGED
            continue
        u, v = uv[k]
        if u + r[k] < -0.5 or v + r[k] < -0.5 or u - r[k] > W - 0.5 or v - r[k] > H - 0.5:
            reasons[pid] = "outside the frame"
        elif (u - r[k] < EDGE_CLEARANCE_PX - 0.5 or v - r[k] < EDGE_CLEARANCE_PX - 0.5
              or u + r[k] > W - 0.5 - EDGE_CLEARANCE_PX or v + r[k] > H - 0.5 - EDGE_CLEARANCE_PX):
            reasons[pid] = "cut by the frame edge"
        elif pred.minor_px[k] < MIN_SEMI_MINOR_PX:
            reasons[pid] = f"too thin in the image (semi-minor axis {pred.minor_px[k]:.2f} px)"
    finite = np.flatnonzero(np.isfinite(uv[:, 0]))
    order = _depth_order(pred)
    if len(finite) > 1:
        tree = cKDTree(uv[finite])
        for a, b in tree.query_pairs(float(2 * r[finite].max() + TOUCH_GAP_PX)):
            i, j = finite[a], finite[b]
            if np.linalg.norm(uv[i] - uv[j]) < r[i] + r[j] + TOUCH_GAP_PX:
                for m, o in ((i, j), (j, i)):
                    reasons.setdefault(ids[m], _touch_reason(pred, order, m, o, ids[o]))
    matched = dict(zip(det.ids, det.uv))
    if matched:
        tree = cKDTree(blobs)
        for pid, p in matched.items():
            if pid in reasons:
                continue
            b = tree.query(p)[1]
            a, m = r[index[pid]], pred.minor_px[index[pid]]
            low = AREA_RANGE[0] * np.pi * max(a - BLUR_PX, 0.0) * max(m - BLUR_PX, 0.0)
            high = AREA_RANGE[1] * np.pi * (a + BLUR_PX) * (m + BLUR_PX)
            if not low <= areas[b] <= high:
                reasons[pid] = (f"blob area {areas[b]:.0f} px outside {low:.0f}..{high:.0f} px for its predicted "
                                "ellipse (merged, occluded or not it)")
    keep = [k for k, pid in enumerate(det.ids) if pid not in reasons]
    det.excluded.update({pid: why for pid, why in reasons.items()
                         if pid in matched or pid in det.missing or pid in det.ambiguous or pid in det.duplicated})
    for group in (det.missing, det.ambiguous, det.duplicated):
        group[:] = [p for p in group if p not in reasons]
    det.ids = [det.ids[k] for k in keep]
    det.uv = det.uv[keep].reshape(-1, 2)
    _explain_unmatched(det, blobs, ids, pred)
    return det


def _depth_order(pred):
    """{(k, j): Overlap} for the footprints that overlap (``occlusion``): how target j's
    image lies against target k's; empty without footprints."""
    if pred.footprints is None:
        return {}
    return {(k, o.obj): o for k, over in enumerate(overlaps(pred.footprints)) for o in over}


def _touch_reason(pred, order, m, o, other):
    """Why target m, whose image touches or overlaps target o's, is not used: their blobs
    merge or one biases the other's centroid; where the footprints say one hides part of the
    other, the reason says so."""
    how = order.get((m, o))
    if how is not None and how.covered > 0 and how.order == "front":
        return hidden_reason(pred.footprints, how)
    if how is not None and how.covered > 0 and how.order == "behind":
        return f"its image overlaps target {other}'s, which it partly hides (their blobs merge)"
    return f"touches or overlaps target {other}'s image"


def _explain_unmatched(det, blobs, ids, pred):
    """A reason for every missing, ambiguous or duplicated target, from the last
    prediction's gates and the blobs near it."""
    index = {pid: k for k, pid in enumerate(ids)}
    g = gates(pred)
    tree = cKDTree(blobs) if len(blobs) else None
    for pid in det.missing:
        k = index[pid]
        bound = float(pred.err_px[k])
        if not np.isfinite(g[k]):
            nn = float(nearest_neighbour_distance(pred.uv)[k])
            det.reasons[pid] = (f"not matched: its prediction's bound ({bound:.1f} px) is too wide for its nearest "
                                f"neighbour {nn:.1f} px away (a neighbour's blob could be nearer than its own)")
        else:
            near = 0 if tree is None else len(tree.query_ball_point(pred.uv[k], 2 * bound + pred.radius_px[k]))
            det.reasons[pid] = (f"no bright component within {g[k]:.1f} px of its prediction" +
                                (f" ({near} within {2 * bound + pred.radius_px[k]:.1f} px)" if near else ""))
    for pid in det.ambiguous:
        k = index[pid]
        n = 0 if tree is None else len(tree.query_ball_point(pred.uv[k], g[k])) if np.isfinite(g[k]) else 0
        det.reasons[pid] = f"{n} bright components within its gate ({g[k]:.1f} px): not guessed which"
    for pid in det.duplicated:
        det.reasons[pid] = "its bright component lies in another target's gate too: not guessed which"
