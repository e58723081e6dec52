"""The result of detecting a target field."""

from dataclasses import dataclass, field

import numpy as np

# what a detector that gives no reason of its own means by each group
DEFAULT_REASONS = {"missing": "not found where it should be seen",
                   "ambiguous": "more than one candidate where it should be",
                   "duplicated": "claimed by two targets, or its id seen at two places"}


@dataclass
class Detections:
    ids: list                     # matched target ids, in the scene's order
    uv: np.ndarray                # (N, 2) px
    missing: list = field(default_factory=list)      # no detection where the target should be
    duplicated: list = field(default_factory=list)   # two targets claim one detection, or one id is seen twice
    ambiguous: list = field(default_factory=list)    # two detections where one target should be
    unmatched_blobs: int = 0
    notes: list = field(default_factory=list)
    excluded: dict = field(default_factory=dict)     # id: why it is not used (seen, but its centre would be biased)
    blobs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # every candidate found, px
    raw_uv: dict = field(default_factory=dict)       # id: the detector's own position (ChArUco: OpenCV's corner)
    reasons: dict = field(default_factory=dict)      # id: why a missing, ambiguous or duplicated target is so

    def unused(self) -> dict:
        """Every target found in no group but ``ids``, with its reason: the excluded ones,
        then the missing, ambiguous and duplicated ones (``reasons``; a default where a
        detector gave none)."""
        out = {i: ("excluded", why) for i, why in self.excluded.items()}
        for status, group in (("missing", self.missing), ("ambiguous", self.ambiguous),
                              ("duplicated", self.duplicated)):
            for i in group:
                out.setdefault(i, (status, self.reasons.get(i, DEFAULT_REASONS[status])))
        return out

    @classmethod
    def empty(cls):
        return cls([], np.zeros((0, 2)))
