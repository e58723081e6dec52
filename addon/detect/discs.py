"""Disc targets: the bright components of the image, matched to the targets through a
camera model (``correspondence``)."""

from .blobs import THRESHOLD, find_components
from .correspondence import Model, Prediction, correspond
from .detections import Detections


def detect_discs(img, ids, model: Model, threshold=THRESHOLD,
                 dark_surround=False) -> tuple[Detections, Prediction | None]:
    """Discs of ``ids`` in ``img``: (Detections with exclusions and their reasons, the
    model's last Prediction). ``dark_surround``: printed dots on black rings, on a lit
    background (``blobs``)."""
    return correspond(find_components(img, threshold, dark_surround=dark_surround), ids, model, img.shape)
