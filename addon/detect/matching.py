"""Blobs to targets by predicted position.

Each prediction takes the nearest blob inside a gate. A prediction with no blob in its
gate is *missing*, one with two is *ambiguous*, a blob claimed by two predictions is
*duplicated*; none of these is guessed.

The gate is one for the whole image: ``GATE_SPACING_FACTOR`` times the smallest predicted
spacing of any pair, so that no gate can hold two targets' blobs.
"""

import numpy as np

from .detections import Detections

GATE_SPACING_FACTOR = 0.4  # < 0.5: two neighbours' gates never overlap
LONE_TARGET_GATE_PX = 20.0  # the gate when there is only one prediction (no spacing)


def spacing_gate(predicted) -> float:
    """GATE_SPACING_FACTOR x the smallest distance between two predictions (px)."""
    predicted = np.asarray(predicted, float)
    if len(predicted) < 2:
        return LONE_TARGET_GATE_PX
    d = np.linalg.norm(predicted[:, None] - predicted[None], axis=-1)
    d[np.diag_indices_from(d)] = np.inf
    return GATE_SPACING_FACTOR * float(d.min())


def match_by_prediction(blobs, ids, predicted, gate=None) -> Detections:
    """Assign blobs (M, 2) to targets with predicted pixels (N, 2). Returns Detections."""
    predicted = np.asarray(predicted, float)
    if gate is None:
        gate = spacing_gate(predicted)
    det = Detections.empty()
    if len(blobs) == 0:
        det.missing = list(ids)
        return det
    dist = np.linalg.norm(predicted[:, None] - blobs[None], axis=-1)  # (N, M)
    claims = {}
    chosen = {}
    for i, pid in enumerate(ids):
        inside = np.flatnonzero(dist[i] <= gate)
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
