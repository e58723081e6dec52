"""Blobs to targets by predicted position.

Each prediction takes the nearest blob inside a gate. A prediction with no blob in its
gate is *missing*, one with two is *ambiguous*, a blob claimed by two predictions is
*duplicated*; none of these is guessed.

Gates are per target (``correspondence.gates``: each target's own error bound, capped at
``GATE_SPACING_FACTOR`` times the distance to its nearest predicted neighbour) or, by
default, one for the whole image: GATE_SPACING_FACTOR times the smallest spacing.
"""

import numpy as np

from .detections import Detections

GATE_SPACING_FACTOR = 0.4  # < 0.5: two neighbours' gates never overlap
LONE_TARGET_GATE_PX = 20.0  # the gate when there is only one prediction (no spacing)


def nearest_neighbour_distance(predicted) -> np.ndarray:
    """(N,) distance from each prediction to its nearest other one (inf when alone or
    when either is NaN: a target behind the camera crowds no one)."""
    p = np.asarray(predicted, float)
    if len(p) < 2:
        return np.full(len(p), np.inf)
    d = np.linalg.norm(p[:, None] - p[None], axis=-1)
    d[np.diag_indices_from(d)] = np.inf
    return np.where(np.isnan(d), np.inf, d).min(axis=1)


def spacing_gate(predicted) -> float:
    """GATE_SPACING_FACTOR x the smallest distance between two predictions (px)."""
    predicted = np.asarray(predicted, float)
    if len(predicted) < 2:
        return LONE_TARGET_GATE_PX
    d = np.linalg.norm(predicted[:, None] - predicted[None], axis=-1)
    d[np.diag_indices_from(d)] = np.inf
    return GATE_SPACING_FACTOR * float(d.min())


def match_by_prediction(blobs, ids, predicted, gate=None) -> Detections:
    """Assign blobs (M, 2) to targets with predicted pixels (N, 2) (NaN: not predicted),
    each inside its gate: one number for all, or (N,) one per target (default: the
    spacing gate). Returns Detections."""
    predicted = np.asarray(predicted, float)
    if gate is None:
        gate = spacing_gate(predicted)
    gate = np.broadcast_to(np.asarray(gate, float), (len(predicted),))
    det = Detections.empty()
    if len(blobs) == 0:
        det.missing = list(ids)
        return det
    with np.errstate(invalid="ignore"):
        dist = np.linalg.norm(predicted[:, None] - blobs[None], axis=-1)  # (N, M); NaN: no prediction
    claims = {}
    chosen = {}
    for i, pid in enumerate(ids):
        with np.errstate(invalid="ignore"):
            inside = np.flatnonzero(dist[i] <= gate[i])
        if len(inside) == 0:
            det.missing.append(pid)
        elif len(inside) > 1:
            det.ambiguous.append(pid)
        else:
            chosen[pid] = int(inside[0])
            claims.setdefault(int(inside[0]), []).append(pid)
    for pids in claims.values():
        if len(pids) > 1:
            det.duplicated.extend(pids)
            for p in pids:
                chosen.pop(p)
    order = [p for p in ids if p in chosen]
    det.ids = order
    det.uv = blobs[[chosen[p] for p in order]].reshape(-1, 2)
    det.unmatched_blobs = len(blobs) - len(set(chosen.values()))
    return det
