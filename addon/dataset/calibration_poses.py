"""Calibration-grade poses (``dltlab dataset --poses calibration``; pure: no bpy).

A dataset that feeds a calibration must fill the frame with observations: random poses
of a board around one camera observe the middle of the frame, and a calibration fitted
to them is wrong where no board was seen (mrcal's documentation, "dancing" study: close-ups
that fill the frame, tilts of about 45 degrees, many views). This planner chooses the
views from a finite set of candidates so that every cell of the frame (``cells``, 8 x 6 by
default) holds observations, the corners and edges about as often as the centre (20
planned views of one board: 17-39 observations in a border cell, 32-49 in an inner one;
``benchmarks/calibration_views.py``).

**The field's frame.** Its centre c is the targets' centroid, its normal n their mean
normal (``Scene.target_normals``: a ChArUco board's own, a disc's towards the declared
camera; the plane's normal towards the declared camera where they cancel), and its axes
e1, e2 the principal directions of the targets in the plane normal to n, e1 x e2 = n, e1
on the side of the declared camera's image x (an SVD's sign is not defined). A
planar board, a pair of boards or a 3-D field are all planned the same way.

**A candidate** is the camera frontal to the field (image x, y, z along e1, e2, n), rolled
by ``roll`` about its axis, then tilted by ``tilt`` about the image-plane axis at angle
``azimuth`` from image x: the optical axis makes exactly ``tilt`` with the field's normal,
about both image axes as the azimuth turns. The camera centre lies on the ray of the
*aim pixel* (a cell's centre, jittered by the seed) at ``distance`` from c, so the field's
centre images there (distortion aside). Distances are multiples (DISTANCES) of the
frontal fill distance, at which the field just fills the frame: close-ups that fill it
(1), and two farther (the field about a half and two thirds of the frame). Tilts
(``tilt_classes``): all of ``max_tilt_deg`` in 8 directions, none, and half of it in 4;
rolls ROLLS_DEG, each jittered by up to ROLL_JITTER_DEG from the seed (one jitter per
distance, tilt and roll): cells x 3 distances x 13 tilts x 4 rolls candidates in all.

**The limits** (a candidate outside them is dropped):

* a target counts as observed where ``project_to_pixels`` (the one visibility rule, the
  truth's) puts it inside the frame and the camera sees its front within FACING_DEG of
  its normal;
* the whole field in the frame, or, for a view that reaches past the frame's edge, at
  least PARTIAL_SHARE of its targets observed (ChArUco corners are found on part of a
  board);
* every observed target in focus where the scene has ``camera.aperture``: its blur
  circle at most MAX_BLUR_PX (``lens.blur_diameter_px``);
* at least ``min_visible`` targets observed.

**The choice** is greedy and in order, so the first k views of a plan are the plan of k
views: view k takes its distance from DISTANCES and its tilt from the tilt list in turn
(3 and 13 are coprime: every pairing comes once in 39 views), and among the candidates of
that class (all candidates, where none of it is left) the one whose observations add the
most to sum over cells of log(1 + observations in the cell): a cell with none gains most,
so the views go where the frame is empty. No candidate is chosen twice; a plan asking for
more views than there are candidates within the limits is refused (``InputError``, with
the number the field allows). Ties go to the earlier candidate of a seeded shuffle.
"""

import json
import math
from functools import lru_cache

import numpy as np

from .. import lens
from ..core import Eop
from ..core.frames import opencv_frame_to_image_frame, pixel_calibration_matrix, project_to_pixels
from ..core.rotation import opk_from_rotation
from ..errors import InputError
from ..scene_file import MIN_VISIBLE

CELLS = (8, 6)               # default cells over the frame (along u, along v)
MAX_CELLS = 256              # the candidates grow with the cells (156 each): 16 x 16 plans in seconds
MAX_TILT_DEG = 45.0          # default largest tilt of the optical axis to the field's normal (mrcal's dance)
# of the frontal fill distance, in the order views take them: the close-up reaches the
# frame's edges, the farthest puts a whole board in a corner cell's reach
DISTANCES = (1.0, 2.2, 1.5)
ROLLS_DEG = (0.0, 30.0, 90.0, -30.0)
ROLL_JITTER_DEG = 10.0
AIM_JITTER = 0.25            # of a cell's size, each way
# a target seen more obliquely than this is not observed: a 45 degree tilt plus half a
# wide lens's field of view, and a margin below edge-on, where markers stop decoding
FACING_DEG = 75.0
# a view past the frame's edge observes at least this share: enough of a board for its
# homography and the lens's pull near the corner
PARTIAL_SHARE = 0.5
# in focus: a blur circle of 2 px moved ChArUco corners by a few thousandths of a pixel
# (benchmarks/degradation.py, 2 px defocus); beyond it corners start to be lost
MAX_BLUR_PX = 2.0
STREAM = 0xCA1               # the seed's stream for this planner, apart from the others'


def parse_cells(spec, width_px=None, height_px=None, what="--cells", text=True):
    """(nx, ny) from 'NXxNY' (the command line; ``text`` False: only a pair of integers, as
    dataset.json holds them) or a pair of integers, at most MAX_CELLS and, given the frame,
    no more cells than pixels along each axis; InputError naming ``what`` and the bad value."""
    bad = InputError(f"{what} must be NXxNY with two positive integers, e.g. 8x6; got {spec!r}")
    if not text and not isinstance(spec, (list, tuple)):
        raise bad
    if isinstance(spec, (list, tuple)):
        if not all(isinstance(p, int) and not isinstance(p, bool) for p in spec):
            raise bad
        parts = list(spec)
    else:
        parts = str(spec).lower().split("x")
    try:
        nx, ny = (int(p) for p in parts)
    except (TypeError, ValueError):
        raise bad from None
    if nx <= 0 or ny <= 0:
        raise bad
    if nx * ny > MAX_CELLS or (width_px is not None and (nx > width_px or ny > height_px)):
        raise InputError(f"{what} {nx}x{ny}: at most {MAX_CELLS} cells, and no more than the frame's pixels "
                         "along each axis")
    return nx, ny


def check_options(max_tilt_deg):
    if not (isinstance(max_tilt_deg, (int, float)) and math.isfinite(max_tilt_deg) and 0 <= max_tilt_deg < 90):
        raise InputError(f"--max-tilt-deg must be at least 0 and below 90 (a tilt of 90 degrees sees the "
                         f"board edge on); got {max_tilt_deg}")


def tilt_classes(max_tilt_deg):
    """[(tilt rad, azimuth rad)], in the order views take them: full tilts alternating
    about image x and y and both diagonals, then frontal, then half tilts."""
    full = [0, 180, 90, 270, 45, 225, 135, 315]
    out = [(math.radians(max_tilt_deg), math.radians(a)) for a in full]
    out.append((0.0, 0.0))
    out += [(math.radians(max_tilt_deg / 2), math.radians(a)) for a in (0, 90, 180, 270)]
    return out


def unit_normals(sc):
    """(N, 3): each target's normal (``Scene.target_normals``), of unit length."""
    normals = sc.target_normals()
    return normals / np.linalg.norm(normals, axis=1, keepdims=True)


def field_frame(sc):
    """(c, e1, e2, n): the field's centre and axes (module docstring)."""
    P = sc.points
    c = P.mean(axis=0)
    n = unit_normals(sc).mean(axis=0)
    towards = sc.eop.centre - c
    if np.linalg.norm(n) < 0.1:      # normals that cancel: the plane's, towards the declared camera
        n = np.linalg.svd(P - c)[2][-1]
        n = n if n @ towards >= 0 else -n
    n = n / np.linalg.norm(n)
    Q = (P - c) - np.outer((P - c) @ n, n)
    if np.linalg.norm(Q) < 1e-12:
        raise InputError("calibration poses need targets spread over a plane or a volume; these lie on a line")
    e1 = np.linalg.svd(Q)[2][0]
    e1 = e1 - (e1 @ n) * n
    e1 /= np.linalg.norm(e1)
    x0 = sc.eop.R_image_to_ground[:, 0]
    if e1 @ x0 < 0 or (abs(e1 @ x0) < 1e-9 and e1 @ sc.eop.R_image_to_ground[:, 1] < 0):
        e1 = -e1
    e2 = np.cross(n, e1)
    return c, e1, e2, n


def candidate_rotation(e1, e2, n, tilt_rad, azimuth_rad, roll_rad):
    """R image to ground: frontal (image x, y, z = e1, e2, n), rolled about the axis, then
    tilted about the image axis at ``azimuth_rad`` from image x."""
    from scipy.spatial.transform import Rotation

    R_front = np.column_stack([e1, e2, n])
    roll = Rotation.from_rotvec([0.0, 0.0, roll_rad])
    tilt = Rotation.from_rotvec(tilt_rad * np.array([math.cos(azimuth_rad), math.sin(azimuth_rad), 0.0]))
    return R_front @ (roll * tilt).as_matrix()


def fill_distance(sc, c, e1, e2):
    """The frontal distance at which the field just fills the frame."""
    K = pixel_calibration_matrix(sc.iop, sc.width_px, sc.height_px, sc.pitch_mm)
    a, b = (sc.points - c) @ e1, (sc.points - c) @ e2
    return max((a.max() - a.min()) * K[0, 0] / sc.width_px, (b.max() - b.min()) * K[1, 1] / sc.height_px)


class Candidates:
    """Every candidate of a scene within the limits: ``eops``, ``cls`` (distance index,
    tilt index), ``hist`` (candidates x cells: observations per cell)."""

    def __init__(self, sc, cells, max_tilt_deg, min_visible, seed):
        nx, ny = cells
        W, H = sc.width_px, sc.height_px
        c, e1, e2, n = field_frame(sc)
        d_fill = fill_distance(sc, c, e1, e2)
        Kinv = np.linalg.inv(pixel_calibration_matrix(sc.iop, W, H, sc.pitch_mm))
        normals = unit_normals(sc)
        rng = np.random.default_rng([seed, STREAM])
        tilts = tilt_classes(max_tilt_deg)
        self.n_tilt = len(tilts)
        self.eops, cls, hist = [], [], []
        cos_facing = math.cos(math.radians(FACING_DEG))
        n_targets = len(sc.points)
        for di, dm in enumerate(DISTANCES):
            for ti, (tilt, az) in enumerate(tilts):
                for roll in ROLLS_DEG:
                    R = candidate_rotation(e1, e2, n, tilt, az,
                                           math.radians(roll + ROLL_JITTER_DEG * rng.uniform(-1, 1)))
                    opk = tuple(float(a) for a in opk_from_rotation(R))
                    R = Eop(0.0, 0.0, 0.0, *opk).R_image_to_ground    # the rotation as the EOP holds it
                    for j in range(ny):
                        for i in range(nx):
                            ju, jv = rng.uniform(-1, 1, 2)
                            u = (i + 0.5 + AIM_JITTER * ju) * W / nx - 0.5
                            v = (j + 0.5 + AIM_JITTER * jv) * H / ny - 0.5
                            # the aim pixel's ray: OpenCV's frame, the image frame, then ground
                            ray = R @ opencv_frame_to_image_frame(Kinv @ [u, v, 1.0])
                            C = c - dm * d_fill * ray / np.linalg.norm(ray)
                            eop = Eop(*map(float, C), *opk)
                            seen, uv = self._observed(sc, eop, normals, cos_facing)
                            if seen is None:
                                continue
                            count = int(seen.sum())
                            if count < min_visible or (count < n_targets and count < PARTIAL_SHARE * n_targets):
                                continue
                            self.eops.append(eop)
                            cls.append((di, ti))
                            hist.append(cell_counts([uv[seen]], W, H, cells).ravel())
        self.cls = np.array(cls, int).reshape(-1, 2)
        self.hist = np.array(hist, float).reshape(-1, nx * ny)
        self.order = rng.permutation(len(self.eops))     # ties: the earlier in this order

    @staticmethod
    def _observed(sc, eop, normals, cos_facing):
        """((N,) bool of the targets observed, (N, 2) px), or (None, None) where the view
        breaks a limit."""
        proj = project_to_pixels(sc.points, sc.iop, eop, sc.width_px, sc.height_px, sc.pitch_mm, sc.dist)
        if not proj.in_front.all():
            return None, None
        to_cam = eop.centre - sc.points
        facing = np.einsum("ij,ij->i", to_cam, normals) >= cos_facing * np.linalg.norm(to_cam, axis=1)
        seen = proj.visible & facing
        if not seen.any():
            return None, None
        if sc.aperture is not None:
            blur = lens.blur_diameter_px(lens.depth(sc.points[seen], eop), sc.aperture["f_number"],
                                         sc.aperture["focus_distance"], sc.iop, sc.pitch_mm)
            if (blur > MAX_BLUR_PX).any():
                return None, None
        return seen, proj.uv


def cell_counts(uv_list, width_px, height_px, cells):
    """(ny, nx) int: observations per cell of every pixel position in ``uv_list`` (arrays
    (n, 2), px, the first pixel's centre at 0; the frame spans -0.5 .. W - 0.5)."""
    nx, ny = cells
    out = np.zeros((ny, nx), int)
    for uv in uv_list:
        uv = np.asarray(uv, float).reshape(-1, 2)
        if not len(uv):
            continue
        i = np.clip(np.floor((uv[:, 0] + 0.5) * nx / width_px).astype(int), 0, nx - 1)
        j = np.clip(np.floor((uv[:, 1] + 0.5) * ny / height_px).astype(int), 0, ny - 1)
        np.add.at(out, (j, i), 1)
    return out


def choose(cands, n_views):
    """Indices into ``cands`` of the plan's views (module docstring)."""
    total = len(cands.eops)
    if total == 0:
        raise InputError(f"--views {n_views}: the field allows no calibration view under these limits: none "
                         f"holds the whole field or half of it in the frame, facing within {FACING_DEG:g} "
                         "degrees, in focus, with --min-visible targets")
    if n_views > total:
        raise InputError(f"--views {n_views}: the field allows {total} calibration views under these limits "
                         f"(tilt, cells, --min-visible, the frame and focus); ask for at most {total}")
    counts = np.zeros(cands.hist.shape[1])
    free = np.ones(total, bool)
    n_dist, n_tilt = len(DISTANCES), cands.n_tilt
    rank = np.empty(total, int)
    rank[cands.order] = np.arange(total)
    chosen = []
    for k in range(n_views):
        want = (k % n_dist, k % n_tilt)
        pool = free & (cands.cls[:, 0] == want[0]) & (cands.cls[:, 1] == want[1])
        if not pool.any():
            pool = free
        gain = np.log1p(counts + cands.hist).sum(axis=1) - np.log1p(counts).sum()
        gain = np.where(pool, gain, -np.inf)
        best = np.flatnonzero(gain == gain.max())
        pick = int(best[np.argmin(rank[best])])
        chosen.append(pick)
        free[pick] = False
        counts += cands.hist[pick]
    return chosen


@lru_cache(maxsize=8)
def _plan(scene_json, n_views, seed, cells, max_tilt_deg, min_visible):
    from ..scene_file import validate

    sc = validate(json.loads(scene_json), "dataset scene")
    cands = Candidates(sc, cells, max_tilt_deg, min_visible, seed)
    return tuple(cands.eops[i] for i in choose(cands, n_views))


def plan(sc, n_views, seed, cells=CELLS, max_tilt_deg=MAX_TILT_DEG, min_visible=MIN_VISIBLE):
    """The plan's EOPs (tuple of ``n_views``), deterministic from (scene, seed, options);
    InputError for bad options or more views than the limits allow. The plan is of the
    scene file's camera (``sc.raw``, validated again: the cache's key), whatever the
    fields of ``sc`` say (a view's own intrinsics, ``intrinsics.view_scene``, are not
    planned for)."""
    check_options(max_tilt_deg)
    cells = parse_cells(cells, sc.width_px, sc.height_px)
    if not (isinstance(n_views, int) and n_views > 0):
        raise InputError(f"--views must be a positive integer; got {n_views}")
    return _plan(json.dumps(sc.raw, sort_keys=True), n_views, int(seed), cells, float(max_tilt_deg),
                 int(min_visible))
