"""ChArUco boards (pure geometry; OpenCV only where a board object is built).

A board is OpenCV's ``CharucoBoard``: ``squares_x`` by ``squares_y`` chessboard squares of
side ``square``, the top-left one black, an ArUco marker of side ``marker`` centred in
every white square. Its frame is OpenCV's: the origin at the board's outer top-left
corner, [+x, +y, +z] == [along the first row, down the columns, into the board], so the
printed face looks along -z. ``pose`` places that frame in the ground:
X = (X, Y, Z) + R(omega, phi, kappa) p_board, R mapping board vectors to ground vectors
as the camera's R maps image vectors (``dltlab.core.rotation``).

The target points are the inner chessboard corners, numbered as ``CharucoDetector``
numbers them: row by row, (i + 1, j + 1) squares from the origin for i < squares_x - 1,
j < squares_y - 1. With several boards in one scene, board b's corner ids and marker ids
follow on from those of the boards before it, so every id names one corner and every
marker one board.
"""

import numpy as np

from .core.rotation import rotation_from_opk

MARGIN_SQUARES = 0.5   # the white margin printed around a board, in squares
# The board's raster, in pixels per square: what Blender textures the board with, and what
# the detector aligns against (a printed board is a raster too: align against the one printed).
# 96 gives 12 pixels per cell of a 4x4 marker of 0.75 squares.
RASTER_PX_PER_SQUARE = 96


def corner_count(board: dict) -> int:
    return (board["squares_x"] - 1) * (board["squares_y"] - 1)


def marker_count(board: dict) -> int:
    return (board["squares_x"] * board["squares_y"]) // 2


def rotation(board: dict) -> np.ndarray:
    p = board["pose"]
    return rotation_from_opk(*np.radians([p["omega_deg"], p["phi_deg"], p["kappa_deg"]]))


def to_ground(board: dict, p_board) -> np.ndarray:
    """Board-frame points (N, 2 or 3) to ground (N, 3)."""
    p = np.asarray(p_board, float)
    if p.shape[1] == 2:
        p = np.column_stack([p, np.zeros(len(p))])
    pose = board["pose"]
    return np.array([pose["X"], pose["Y"], pose["Z"]]) + p @ rotation(board).T


def corners_board(board: dict) -> np.ndarray:
    """(K, 2) inner corners in the board frame, in CharucoDetector's order."""
    s = board["square"]
    return np.array([((i + 1) * s, (j + 1) * s) for j in range(board["squares_y"] - 1)
                     for i in range(board["squares_x"] - 1)], dtype=float)


def normal(board: dict) -> np.ndarray:
    """The ground direction the printed face looks towards (-z of the board frame)."""
    return -rotation(board)[:, 2]


def layout(boards: list) -> list:
    """The boards with their id offsets: [{**board, first_corner_id, first_marker_id}]."""
    out, corner0, marker0 = [], 0, 0
    for b in boards:
        out.append({**b, "first_corner_id": corner0, "first_marker_id": marker0})
        corner0 += corner_count(b)
        marker0 += marker_count(b)
    return out


def targets(boards: list) -> tuple[list, np.ndarray, np.ndarray]:
    """(ids, ground points (N, 3), normals (N, 3)) of every inner corner of every board."""
    ids, pts, normals = [], [], []
    for b in layout(boards):
        c = corners_board(b)
        ids += list(range(b["first_corner_id"], b["first_corner_id"] + len(c)))
        pts.append(to_ground(b, c))
        normals.append(np.tile(normal(b), (len(c), 1)))
    return ids, np.concatenate(pts), np.concatenate(normals)


def cv_board(board: dict, dictionary: str):
    """OpenCV's CharucoBoard for a laid-out board (``layout``), with its marker ids."""
    import cv2

    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    ids = np.arange(board["first_marker_id"], board["first_marker_id"] + marker_count(board), dtype=np.int32)
    return cv2.aruco.CharucoBoard((board["squares_x"], board["squares_y"]), board["square"], board["marker"], d, ids)


def board_image(board: dict, dictionary: str, px_per_square: int):
    """The printed board with its white margin as a float image (rows top to bottom), and
    the margin in board units."""
    m = int(round(MARGIN_SQUARES * px_per_square))
    size = (board["squares_x"] * px_per_square + 2 * m, board["squares_y"] * px_per_square + 2 * m)
    img = cv_board(board, dictionary).generateImage(size, marginSize=m, borderBits=1)
    return img.astype(np.float32) / 255.0, m / px_per_square * board["square"]
