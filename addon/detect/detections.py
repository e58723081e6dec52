"""The result of detecting a target field."""

from dataclasses import dataclass, field

import numpy as np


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

    @classmethod
    def empty(cls):
        return cls([], np.zeros((0, 2)))
