"""Disc targets: blobs matched to predictions from an approximate camera, then matched
again from the first matches' DLT (a second pass with a tighter gate)."""

from .blobs import THRESHOLD, find_blobs
from .detections import Detections
from .matching import match_by_prediction, spacing_gate

MIN_MATCHES_FOR_SECOND_PASS = 6   # the DLT of the first matches needs 6 points
SECOND_PASS_MAX_GATE_PX = 10.0    # the re-predicted positions are good to well under this


def detect_discs(img, ids, predicted_uv, threshold=THRESHOLD, refine=None) -> Detections:
    """Discs: blobs matched to predicted pixels. ``refine(det) -> predicted (N, 2)`` may
    re-predict from the first matches (second pass with a tighter gate)."""
    blobs, _ = find_blobs(img, threshold)
    det = match_by_prediction(blobs, ids, predicted_uv)
    if refine is not None and len(det.ids) >= MIN_MATCHES_FOR_SECOND_PASS:
        better = refine(det)
        if better is not None:
            gate = min(spacing_gate(better), SECOND_PASS_MAX_GATE_PX)
            det2 = match_by_prediction(blobs, ids, better, gate=gate)
            det2.notes.append("second pass: re-predicted from the first matches' DLT")
            det = det2
    det.notes.append(f"{len(blobs)} bright components")
    return det

