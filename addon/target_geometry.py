"""What each target of a scene is in the ground: its frame and its outline (pure).

One rule for Blender (``blender.targets`` builds the objects from it) and for the check
(``check.observe`` projects the outlines to reason about which target hides which):

* a disc or marker lies in the plane through its point normal to ``Scene.target_normals()``;
  its frame is ``frame_from_z(normal, up)``, [+x, +y, +z] == [right, up, out of the face]
  as the declared camera sees it, ``up`` being the declared camera's image +y in the ground;
* a disc is a circle of diameter ``targets.size``;
* a marker is its black square of side ``targets.size`` inside a white quiet zone of
  QUIET_CELLS cells: its outline is the outer square, ``size * (cells + 2 QUIET_CELLS) / cells``
  across, ``cells`` being the dictionary's bits plus the black border (6 for DICT_4X4);
* a ChArUco board is its printed quad with a white margin of ``boards.MARGIN_SQUARES``;
  its inner corners are the targets, and what a corner needs to be measured is the
  alignment patch around it (``detect.charuco.CORNER_PATCH_SQUARES`` on each side).
"""

import numpy as np

from . import boards
from .core.rotation import frame_from_z

QUIET_CELLS = 1        # white cells around a marker's black border (its quiet zone)


def marker_cells(dictionary: str) -> int:
    """The black square's side in cells: the dictionary's bits plus the border on each side."""
    import cv2

    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary)).markerSize + 2


def target_frames(sc) -> np.ndarray:
    """(N, 3, 3) each disc's or marker's frame in the ground, columns [x, y, z] (module
    docstring): z along its normal, y the declared camera's up projected onto its plane."""
    up = sc.eop.R_image_to_ground[:, 1]
    return np.array([frame_from_z(n, up) for n in sc.target_normals()]).reshape(-1, 3, 3)


def marker_extent(sc) -> float:
    """The side of a marker's outline (black square and quiet zone), ground units."""
    cells = marker_cells(sc.dictionary)
    return sc.target_size * (cells + 2 * QUIET_CELLS) / cells


def _square(half, per_edge):
    """(4 per_edge, 2) points around the square [-half, half]^2, counter-clockwise from
    (-half, -half), ``per_edge`` on each edge (its first corner included)."""
    t = np.arange(per_edge) / per_edge
    c = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * half
    return np.concatenate([c[k] + t[:, None] * (c[(k + 1) % 4] - c[k]) for k in range(4)])


def target_outlines(sc, per_edge=1, disc_points=24) -> np.ndarray:
    """(N, K, 3) the outline of every disc (``disc_points`` on its circle) or marker (its
    outer square, ``per_edge`` points an edge; more where a lens bends the edges) in the
    ground."""
    F = target_frames(sc)
    if sc.target_kind == "disc":
        a = 2 * np.pi * np.arange(disc_points) / disc_points
        local = 0.5 * sc.target_size * np.column_stack([np.cos(a), np.sin(a)])
    else:
        local = _square(0.5 * marker_extent(sc), per_edge)
    return sc.points[:, None, :] + np.einsum("nij,kj->nki", F[:, :, :2], local)


def board_outlines(sc, per_edge=1) -> np.ndarray:
    """(B, 4 per_edge, 3) every ChArUco board's printed quad, margin included, in the ground."""
    out = []
    for b in sc.boards:
        m = boards.MARGIN_SQUARES * b["square"]
        w, h = b["squares_x"] * b["square"] + m, b["squares_y"] * b["square"] + m
        c = np.array([[-m, -m], [w, -m], [w, h], [-m, h]], float)
        t = np.arange(per_edge) / per_edge
        ring = np.concatenate([c[k] + t[:, None] * (c[(k + 1) % 4] - c[k]) for k in range(4)])
        out.append(boards.to_ground(b, ring))
    return np.array(out).reshape(len(sc.boards), 4 * per_edge, 3)


def corner_windows(sc, half_squares, per_edge=1) -> tuple[np.ndarray, np.ndarray]:
    """((N, 4 per_edge, 3) the square of ``half_squares`` squares on each side of every
    ChArUco corner, in its board's plane, in the ground; (N,) the board of each corner)."""
    wins, owner = [], []
    for k, b in enumerate(sc.boards):
        ring = _square(half_squares * b["square"], per_edge)
        for q in boards.corners_board(b):
            wins.append(boards.to_ground(b, q + ring))
            owner.append(k)
    return np.array(wins).reshape(-1, 4 * per_edge, 3), np.array(owner, int)
