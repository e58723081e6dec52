"""The smallest ArUco marker dltlab's detector finds for every id, and the settings that lower it.

Synthetic DICT_4X4_250 markers (all 250 ids) as ``blender.targets`` renders them: the black
square of 6 cells, one white quiet-zone cell around it, on a black background,
anti-aliased by area coverage (8 x 8 supersamples a pixel, checked against the exact
renderer of ``tests/detect/detect_synthetic.py`` below), then a Gaussian blur of 0.5 px for
the render's pixel filter and rounding to 8 bits as ``detect_aruco`` does. Each marker has
a random sub-pixel position and an in-plane rotation within +-5 degrees; oblique markers
are foreshortened along one of their own axes (orthographic) and measured by the black
square's SHORTER image side S.

The frames are 1920 x 1280 (``minMarkerPerimeterRate`` is relative to the frame's larger
side: 0.03 is 57 px there, 19 px in a 640 x 480 frame). One frame holds up to 250 markers
on a grid with at least 48 px of black between quiet zones (more than the largest
adaptive-threshold window, so no marker's pixels change another's threshold). Every
setting is measured two ways on the same pixels:

* alone: each marker detected in a crop of its own, the perimeter limit kept in pixels
  (the same as a 1920 x 1280 frame holding only that marker; checked against
  ``detect_aruco`` on such frames below);
* crowd: all markers of the frame detected at once, as in a real scene. OpenCV 4.11's
  ``identifyCandidates`` visits the candidate tree level by level (innermost first) and
  stops when a counter reaches the number of candidates; it counts the enclosing
  contours of every identified marker twice, so in a frame with many markers it stops
  after the first one to three levels. A marker whose own square lies deeper (white-cell
  holes, duplicate contours from several threshold windows nested inside it) is never
  examined, and the enclosing contours of found markers on the levels it does examine are
  decoded too (some read as another id). Section 6 shows it on the known 640 x 480 case.

``found`` counts markers whose own id was detected within S/2 of their centre; ``F`` (wrong
ids) counts detections of another id (or far from any marker), by the contour read: the
dark ring around the quiet zone ("enclosing"), one inside the square ("inner"), or the
marker's square itself. S_all is the smallest side from which every id was found, alone, at
every measured side up to 40 px (over all placements).

Sections: 1 checks (renderer, detect_aruco); 2 each detector parameter alone, near the
limit; 3 fronto-parallel, 8-40 px, two placements of every id; 4 tilted 45 and 60 degrees;
5 larger markers in a crowd; 6 the 640 x 480 layout where id 21 went missing, with the
candidate tree from a transcription of OpenCV 4.11's detectMarkers (checked against it);
7 ``detect_aruco`` with a camera model's prediction (``dltlab check``'s path: upscaled
crops around the predicted markers), 6-16 px, square-on and at 60 degrees, every id once.
About 450 s on 2 cores (--quick: fewer sides and placements, about 170 s).

    python benchmarks/aruco_min_size.py [--quick] [--seed 0]

The figures are in docs/benchmarks/detection.md (ArUco markers); the run prints them.

The last line is ``min_marker_side_px=S``: S_all for the settings dltlab uses,
fronto-parallel markers, alone, without a prediction; the lines before it give the
60-degree figure, the figures with OpenCV's own 4 px per cell (the setting before this
benchmark), and ``predicted_min_marker_side_px`` (section 7, the path of ``dltlab check``).
"""

import argparse
import sys
import time
from collections import Counter
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "detect"))
from detect_synthetic import DICTIONARY, apply_h, marker_bits, marker_image  # noqa: E402

from dltlab.detect.aruco import (  # noqa: E402
    MIN_MARKER_DISTANCE_RATE,
    MIN_MARKER_PERIMETER_RATE,
    PERSPECTIVE_PX_PER_CELL,
    detect_aruco,
)
from dltlab.detect.correspondence import Prediction  # noqa: E402

DICT = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY))
CELLS = DICT.markerSize + 2           # the black square, in cells
N_IDS = 250
FRAME = (1280, 1920)                  # rows, columns
FRAME_MAX = max(FRAME)
BLUR_PX = 0.5
MAX_ROT_DEG = 5.0
GAP_PX = 48                           # black between neighbouring quiet zones, at least
SS = 8                                # supersamples per pixel and axis
PATTERN_PX = 32                       # pattern image pixels per cell for the supersampled warp

# Settings: overrides of dltlab's DetectorParameters (detect_aruco: CORNER_REFINE_NONE,
# minMarkerDistanceRate, minMarkerPerimeterRate and perspectiveRemovePixelPerCell from
# dltlab.detect.aruco, the rest OpenCV 4.11's defaults).
DLTLAB = "dltlab"
PROPOSED = "opencv-ppc4"   # the previous setting: OpenCV's 4 px per cell
# "minPerimeterPx" (this benchmark's key) sets minMarkerPerimeterRate to that many pixels
# of the image's larger side; without it the rate is dltlab's 0.03 (57 px at 1920).
MAIN = {
    DLTLAB: {},
    PROPOSED: {"perspectiveRemovePixelPerCell": 4},
    "ppc8+perim48": {"perspectiveRemovePixelPerCell": 8, "minPerimeterPx": 48},
    "margin.25": {"perspectiveRemoveIgnoredMarginPerCell": 0.25},
    "perim19": {"minPerimeterPx": 19},
}
# one parameter at a time, on top of perim19 (below 15 px the perimeter limit hides all else)
BASE = {"minPerimeterPx": 19}
SCREEN = {
    "perim19": {},
    "perim29": {"minPerimeterPx": 29},
    "perim38": {"minPerimeterPx": 38},
    "perim48": {"minPerimeterPx": 48},
    "winMin5": {"adaptiveThreshWinSizeMin": 5},
    "winMax13": {"adaptiveThreshWinSizeMax": 13},
    "winStep5": {"adaptiveThreshWinSizeStep": 5},
    "winStep20": {"adaptiveThreshWinSizeStep": 20},
    "approx.02": {"polygonalApproxAccuracyRate": 0.02},
    "approx.05": {"polygonalApproxAccuracyRate": 0.05},
    "cornerDist0": {"minCornerDistanceRate": 0.0},
    "cornerDist.1": {"minCornerDistanceRate": 0.1},
    "ppc6": {"perspectiveRemovePixelPerCell": 6},
    "ppc8": {"perspectiveRemovePixelPerCell": 8},
    "ppc8+margin.25": {"perspectiveRemovePixelPerCell": 8, "perspectiveRemoveIgnoredMarginPerCell": 0.25},
    "margin.25": {"perspectiveRemoveIgnoredMarginPerCell": 0.25},
    "otsu2": {"minOtsuStdDev": 2.0},
    "otsu10": {"minOtsuStdDev": 10.0},
    "distRate.03": {"minMarkerDistanceRate": 0.03},
    "distRate.05": {"minMarkerDistanceRate": 0.05},
    "distRate.125": {"minMarkerDistanceRate": 0.125},
}


def params(over=None, frame_max=FRAME_MAX, image_max=None):
    """DetectorParameters as detect_aruco builds them for a frame whose larger side is
    ``frame_max``, plus ``over``, for an image (the frame or a crop of it) whose larger side
    is ``image_max``: the perimeter limits stay the frame's in pixels."""
    over = dict(over or {})
    image_max = image_max or frame_max
    p = cv2.aruco.DetectorParameters()
    p.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    p.minMarkerDistanceRate = MIN_MARKER_DISTANCE_RATE
    p.minMarkerPerimeterRate = MIN_MARKER_PERIMETER_RATE
    p.perspectiveRemovePixelPerCell = PERSPECTIVE_PX_PER_CELL
    per_min = over.pop("minPerimeterPx", int(p.minMarkerPerimeterRate * frame_max))
    per_max = p.maxMarkerPerimeterRate * frame_max
    p.minMarkerPerimeterRate = (per_min + 0.5) / image_max
    p.maxMarkerPerimeterRate = per_max / image_max
    for k, v in over.items():
        setattr(p, k, v)
    return p


def perimeter_px(over, frame_max=FRAME_MAX):
    return (over or {}).get("minPerimeterPx", int(0.03 * frame_max))


# --------------------------------------------------------------------------- rendering

def homography(side, centre, angle, tilt=0.0, axis=0):
    """Pattern cells (black square [0, CELLS]^2) -> pixels: a square of ``side`` px rotated by
    ``angle``, or, tilted, a rectangle whose shorter side is ``side`` (the other is
    side / cos(tilt)) along the marker's axis ``axis``."""
    s = np.array([side / CELLS, side / CELLS])
    s[axis] /= np.cos(tilt)
    c, n = np.cos(angle), np.sin(angle)
    A = np.array([[c, -n], [n, c]]) @ np.diag(s)
    t = np.asarray(centre, float) - A @ np.array([CELLS / 2, CELLS / 2])
    return np.array([[A[0, 0], A[0, 1], t[0]], [A[1, 0], A[1, 1], t[1]], [0.0, 0.0, 1.0]])


_PATTERNS = {}


def _pattern(marker_id):
    """The marker, its quiet zone and two cells of black, PATTERN_PX pixels per cell."""
    if marker_id not in _PATTERNS:
        a = np.pad(np.pad(marker_bits(marker_id), 1, constant_values=1.0), 2, constant_values=0.0)
        _PATTERNS[marker_id] = np.kron(a, np.ones((PATTERN_PX, PATTERN_PX))).astype(np.float32)
    return _PATTERNS[marker_id]


def add_marker(img, marker_id, H, ss=SS):
    """Add the marker (quiet zone and square) warped by H to ``img`` (black there): each
    pixel's coverage from ss x ss point samples (nearest cell) averaged."""
    quiet = apply_h(H, [[-1, -1], [CELLS + 1, -1], [CELLS + 1, CELLS + 1], [-1, CELLS + 1]])
    j0, i0 = np.maximum(np.floor(quiet.min(axis=0)).astype(int) - 2, 0)
    j1, i1 = np.minimum(np.ceil(quiet.max(axis=0)).astype(int) + 3, [img.shape[1], img.shape[0]])
    sub = np.array([[1 / ss, 0, j0 + 0.5 / ss - 0.5], [0, 1 / ss, i0 + 0.5 / ss - 0.5], [0, 0, 1]])
    pat = np.array([[PATTERN_PX, 0, 3 * PATTERN_PX - 0.5], [0, PATTERN_PX, 3 * PATTERN_PX - 0.5], [0, 0, 1]])
    M = pat @ np.linalg.inv(H) @ sub               # supersample -> pattern image pixel
    fine = cv2.warpPerspective(_pattern(marker_id), M, ((j1 - j0) * ss, (i1 - i0) * ss),
                               flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP, borderValue=0)
    img[i0:i1, j0:j1] += cv2.resize(fine, (j1 - j0, i1 - i0), interpolation=cv2.INTER_AREA)


def to8(img):
    return np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)


def finish(img, blur=BLUR_PX):
    np.clip(img, 0.0, 1.0, out=img)
    return cv2.GaussianBlur(img, (0, 0), blur) if blur > 0 else img


def frames(side, ids, rng, tilt=0.0):
    """Yield (8-bit frame, [(id, centre, H)]) holding markers of ``ids`` on a grid."""
    long_side = side / np.cos(tilt)
    pitch = 1.5 * long_side + GAP_PX
    nx, ny = int((FRAME[1] - 2 * GAP_PX) // pitch), int((FRAME[0] - 2 * GAP_PX) // pitch)
    k = 0
    while k < len(ids):
        img = np.zeros(FRAME, np.float32)
        truth = []
        for r in range(ny):
            for q in range(nx):
                if k == len(ids):
                    break
                centre = np.array([GAP_PX + (q + 0.5) * pitch, GAP_PX + (r + 0.5) * pitch]) + rng.uniform(-0.5, 0.5, 2)
                H = homography(side, centre, np.radians(rng.uniform(-MAX_ROT_DEG, MAX_ROT_DEG)), tilt,
                               int(rng.integers(2)))
                add_marker(img, int(ids[k]), H)
                truth.append((int(ids[k]), centre, H))
                k += 1
        yield to8(finish(img)), truth


# --------------------------------------------------------------------------- detection

def _mean_side(q):
    return float(np.linalg.norm(q - np.roll(q, 1, 0), axis=1).mean())


def _judge(detections, truth, side):
    """(ids found at their marker, wrong ids [(marker id, id read, the quad's mean side / the
    marker square's)])."""
    centres = np.array([c for _, c, _ in truth])
    found, false = set(), []
    for corners, i in detections:
        q = corners.reshape(4, 2)
        m = q.mean(axis=0)
        k = int(np.argmin(np.linalg.norm(centres - m, axis=1)))
        if truth[k][0] == i and np.linalg.norm(centres[k] - m) < side / 2:
            found.add(i)
        else:
            square = apply_h(truth[k][2], [[0, 0], [CELLS, 0], [CELLS, CELLS], [0, CELLS]])
            false.append((truth[k][0], int(i), _mean_side(q) / _mean_side(square)))
    return found, false


def _detect(detector, img8):
    corners, ids, _ = detector.detectMarkers(img8)
    return [] if ids is None else list(zip(corners, ids.ravel().tolist()))


def detect_crowd(img8, truth, over, side):
    return _judge(_detect(cv2.aruco.ArucoDetector(DICT, params(over)), img8), truth, side)


def crop_half(side, tilt):
    return int(side / np.cos(tilt) + 16)


def detect_alone(img8, truth, over, side, tilt=0.0):
    """Each marker in its own crop (its quiet zone and >= 16 px of black), the perimeter
    limits kept in FRAME pixels."""
    h = crop_half(side, tilt)
    det = cv2.aruco.ArucoDetector(DICT, params(over, FRAME_MAX, 2 * h))
    pad = np.pad(img8, h)
    found, false = set(), []
    for t in truth:
        x, y = int(round(t[1][0])), int(round(t[1][1]))
        dets = [(c + np.float32([x - h, y - h]), i) for c, i in _detect(det, pad[y:y + 2 * h, x:x + 2 * h])]
        f, w = _judge(dets, [t], side)
        found |= f
        false += w
    return found, false


def sweep(configs, sides, tilt, placements, rng, crowd=True, log=None):
    """res[name][side] = dict(n, alone, alone_false, crowd, crowd_false, alone_missed, crowd_missed)."""
    res = {k: {} for k in configs}
    for side in sides:
        t0 = time.perf_counter()
        acc = {k: dict(n=0, alone=0, alone_false=[], crowd=0, crowd_false=[], alone_missed=Counter(),
                       crowd_missed=Counter()) for k in configs}
        for _ in range(placements):
            for img8, truth in frames(side, np.arange(N_IDS), rng, tilt):
                ids = {t[0] for t in truth}
                for k, over in configs.items():
                    a = acc[k]
                    a["n"] += len(truth)
                    f, w = detect_alone(img8, truth, over, side, tilt)
                    a["alone"] += len(f)
                    a["alone_false"] += w
                    a["alone_missed"].update(ids - f)
                    if crowd:
                        f, w = detect_crowd(img8, truth, over, side)
                        a["crowd"] += len(f)
                        a["crowd_false"] += w
                        a["crowd_missed"].update(ids - f)
        for k in configs:
            res[k][side] = acc[k]
        if log:
            log(f"  side {side:>3} px: {time.perf_counter() - t0:.1f} s")
    return res


def s_all(res_cfg, key="alone"):
    """The smallest measured side from which every marker was found at every larger side."""
    sides = sorted(res_cfg)
    best = None
    for s in reversed(sides):
        r = res_cfg[s]
        if r[key] < r["n"]:
            break
        best = s
    return best


def print_table(res):
    """Per side: for each setting, % found and wrong ids, alone and in the crowd."""
    names = list(res)
    sides = sorted(res[names[0]])
    print("    " + " " * 10 + " | ".join(f"{n[:23]:^23}" for n in names))
    print("    side    n " + " | ".join(f"{'alone':^11} {'crowd':^11}" for _ in names))
    for s in sides:
        cells = []
        for n in names:
            r = res[n][s]
            cells.append(" ".join(f"{100.0 * r[k] / r['n']:5.1f}% F{len(r[k + '_false']):<3}"
                                  for k in ("alone", "crowd")))
        print(f"    {s:>4} {res[names[0]][s]['n']:>4} " + " | ".join(cells))
    for key in ("alone", "crowd"):
        print(f"    S_all {key}: " + ", ".join(f"{n} {s_all(res[n], key)}" for n in names))


def first_failures(res_cfg, key="alone", missed="alone_missed", sizes=2, top=12):
    """{side: [(id, times missed)]} at the largest ``sizes`` sides below S_all that missed any."""
    s = s_all(res_cfg, key)
    below = [x for x in sorted(res_cfg) if (s is None or x < s) and res_cfg[x][key] < res_cfg[x]["n"]]
    return {x: res_cfg[x][missed].most_common(top) for x in below[-sizes:][::-1]}


def crowd_floor(res_cfg):
    """The lowest % found in the crowd at the sides >= S_all (alone), and where."""
    s = s_all(res_cfg, "alone")
    rows = [(100.0 * r["crowd"] / r["n"], x) for x, r in res_cfg.items() if s is not None and x >= s]
    return min(rows) if rows else (None, None)


def false_kinds(false):
    """Wrong ids by the kind of contour read: 'enclosing' (the quad is >= 1.2x the marker's
    mean side: the dark ring around the quiet zone), 'inner' (< 0.8x), 'square' (the
    marker's own square read as another id)."""
    c = Counter()
    for _, _, r in false:
        c["enclosing" if r >= 1.2 else "inner" if r < 0.8 else "square"] += 1
    return dict(c)


# --------------------------------------------------------------------------- OpenCV 4.11 mirror

def mirror_detect(grey, p):
    """A Python transcription of OpenCV 4.11's ArucoDetector.detectMarkers (no corner
    refinement, no ArUco3) that also returns the candidate tree: [(id, corners)],
    candidates [dict(corners, win, depth, parent, close)], examined flags, decodings."""
    cands = []
    H, W = grey.shape
    minP, maxP = int(p.minMarkerPerimeterRate * max(W, H)), int(p.maxMarkerPerimeterRate * max(W, H))
    for win in range(p.adaptiveThreshWinSizeMin, p.adaptiveThreshWinSizeMax + 1, p.adaptiveThreshWinSizeStep):
        th = cv2.adaptiveThreshold(grey, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, win | 1,
                                   p.adaptiveThreshConstant)
        for c in cv2.findContours(th, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)[0]:
            n = len(c)
            if n < minP or n > maxP:
                continue
            ap = cv2.approxPolyDP(c, n * p.polygonalApproxAccuracyRate, True)
            if len(ap) != 4 or not cv2.isContourConvex(ap):
                continue
            q = ap.reshape(4, 2).astype(np.float32)
            d2 = np.sum((q - np.roll(q, -1, 0)).astype(np.float64) ** 2, axis=1)
            if d2.min() < (n * p.minCornerDistanceRate) ** 2:
                continue
            if (q[1, 0] - q[0, 0]) * (q[2, 1] - q[0, 1]) - (q[1, 1] - q[0, 1]) * (q[2, 0] - q[0, 0]) < 0:
                q[[1, 3]] = q[[3, 1]]
            cands.append(dict(corners=q, win=win | 1, close=[], parent=-1, depth=0,
                              perimeter=np.float32(np.linalg.norm(q - np.roll(q, -1, 0), axis=1).sum())))

    def avg_dist(a, b):
        return np.sqrt(min(np.float32(np.sum((np.roll(a, -f, 0) - b) ** 2)) / 4 for f in range(4)))

    T = sorted(cands, key=lambda c: -c["perimeter"])             # stable, largest first
    gid, groups, sel = [-1] * len(T), [], [True] * len(T)
    for i in range(len(T)):
        for j in range(i + 1, len(T)):
            if avg_dist(T[i]["corners"], T[j]["corners"]) < T[j]["perimeter"] * np.float32(p.minMarkerDistanceRate):
                sel[i] = sel[j] = False
                if gid[i] < 0 and gid[j] < 0:
                    gid[i] = gid[j] = len(groups)
                    groups.append([i, j])
                elif gid[j] < 0:
                    gid[j] = gid[i]
                    groups[gid[i]].append(j)
                elif gid[i] < 0:
                    gid[i] = gid[j]
                    groups[gid[j]].append(i)
        if sel[i]:
            sel[i], gid[i] = False, len(groups)
            groups.append([i])
    b = p.minDistanceToBorder
    for g in groups:
        g.sort()
        q = T[g[0]]["corners"]
        if (q < b).any() or (q[:, 0] > W - 1 - b).any() or (q[:, 1] > H - 1 - b).any():
            continue
        sel[g[0]] = True
        cur = g[0]
        for k in g[1:]:
            module = T[k]["perimeter"] / np.float32(4 * CELLS)
            if avg_dist(T[k]["corners"], T[cur]["corners"]) > np.float32(p.minGroupDistance) * module:
                cur = k
                T[g[0]]["close"].append(T[k])
    S = [T[i] for i in range(len(T)) if sel[i]]
    for i in range(len(S) - 1, -1, -1):
        for j in range(i - 1, -1, -1):
            poly = S[j]["corners"].reshape(-1, 1, 2)
            if all(cv2.pointPolygonTest(poly, (float(x), float(y)), False) >= 0 for x, y in S[i]["corners"]):
                S[i]["parent"] = j
                S[j]["depth"] = max(S[j]["depth"], S[i]["depth"] + 1)
                break

    top = max([c["depth"] for c in S], default=0)
    depths = [[i for i, c in enumerate(S) if c["depth"] == d] for d in range(top + 1)]
    was, examined, got = [False] * len(S), [False] * len(S), [None] * len(S)
    counter, depth = 0, 0
    while counter < len(S):                                   # OpenCV 4.11 identifyCandidates
        for v in depths[depth]:
            was[v] = examined[v] = True
            got[v] = mirror_identify(grey, S[v]["corners"], p)
            for cc in S[v]["close"] if got[v] is None else []:
                got[v] = mirror_identify(grey, cc["corners"], p)
                if got[v] is not None:
                    S[v]["corners"] = cc["corners"]
                    break
        for v in depths[depth]:
            if got[v] is not None:
                par = S[v]["parent"]
                while par != -1:
                    if not was[par]:
                        was[par] = True
                        counter += 1
                    par = S[par]["parent"]
            counter += 1                                       # parents counted above count again here
        depth += 1
    out = [(got[i][0], np.roll(S[i]["corners"], got[i][1], axis=0)) for i in range(len(S)) if got[i] is not None]
    return out, S, examined, got


def mirror_identify(grey, q, p):
    """OpenCV 4.11's _identifyOneCandidate: (id, rotation) or None."""
    cs = p.perspectiveRemovePixelPerCell
    R = CELLS * cs
    m = int(p.perspectiveRemoveIgnoredMarginPerCell * cs)
    M = cv2.getPerspectiveTransform(q, np.float32([[0, 0], [R - 1, 0], [R - 1, R - 1], [0, R - 1]]))
    img = cv2.warpPerspective(grey, M, (R, R), flags=cv2.INTER_NEAREST)
    mean, sd = cv2.meanStdDev(img[cs // 2:R - cs // 2, cs // 2:R - cs // 2])
    if sd[0, 0] < p.minOtsuStdDev:
        bits = np.full((CELLS, CELLS), int(mean[0, 0] > 127), np.uint8)
    else:
        bw = cv2.threshold(img, 125, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)[1]
        cell = bw.reshape(CELLS, cs, CELLS, cs)[:, m:cs - m, :, m:cs - m]
        bits = ((cell > 0).sum(axis=(1, 3)) > ((cs - 2 * m) ** 2) // 2).astype(np.uint8)
    border = np.concatenate([bits[0], bits[-1], bits[1:-1, 0], bits[1:-1, -1]])
    if border.sum() > int(DICT.markerSize ** 2 * p.maxErroneousBitsInBorderRate):
        return None
    ok, idx, rot = DICT.identify(np.ascontiguousarray(bits[1:-1, 1:-1]), p.errorCorrectionRate)
    return (int(idx), int(rot)) if ok else None


# --------------------------------------------------------------------------- sections

def check_renderer(rng):
    """Fast renderer vs the exact one; detect_aruco vs the crop detection of dltlab's settings."""
    worst = 0.0
    agree = n = 0
    for k in range(24):
        side = float(rng.uniform(12, 18))
        H = homography(side, (60 + rng.uniform(-0.5, 0.5), 60 + rng.uniform(-0.5, 0.5)),
                       np.radians(rng.uniform(-MAX_ROT_DEG, MAX_ROT_DEG)), np.radians([0, 45, 60][k % 3]), k % 2)
        mid = int(rng.integers(N_IDS))
        exact, _, _ = marker_image((120, 120), [(mid, H)], blur=0.0)
        fast = np.zeros((120, 120), np.float32)
        add_marker(fast, mid, H)
        np.clip(fast, 0, 1, out=fast)
        worst = max(worst, float(np.abs(fast - exact).max()))
        for over in (MAIN[DLTLAB], MAIN[PROPOSED]):
            res = []
            for im in (exact, fast):
                truth = [(mid, np.array([60.0, 60.0]), H)]
                res.append(mid in detect_alone(to8(finish(im.copy())), truth, over, side, np.radians(60))[0])
            agree += res[0] == res[1]
            n += 1
    print(f"  fast vs exact renderer (24 markers, 12-18 px): max |coverage difference| {worst:.3f}; "
          f"detected alike in {agree}/{n} marker x setting cases")
    agree = n = 0
    for _ in range(40):
        side = int(rng.integers(14, 19))
        mid = int(rng.integers(N_IDS))
        img = np.zeros(FRAME, np.float32)
        centre = np.array([900.0, 600.0]) + rng.uniform(-0.5, 0.5, 2)
        H = homography(side, centre, np.radians(rng.uniform(-MAX_ROT_DEG, MAX_ROT_DEG)))
        add_marker(img, mid, H)
        img = finish(img)
        det = detect_aruco(img, DICTIONARY, [mid])
        mine = mid in detect_alone(to8(img), [(mid, centre, H)], MAIN[DLTLAB], side)[0]
        agree += (mid in det.ids) == mine
        n += 1
    print(f"  detect_aruco on a 1920 x 1280 frame with one marker (14-18 px) vs this benchmark's "
          f"crop detection with dltlab's settings: same verdict in {agree}/{n}")


def id21_case(rng, configs, placements):
    """tests/blender/test_camera_and_loop.py's small ArUco layout: 640 x 480, 4 x 3 markers at
    (100 + 140 c, 90 + 140 r) +- 5 px, sides 66 / 73 / 82 px by level (target 0.22 at 1.6-2.0 m,
    c = 600 px), first id 10 (bottom-right id 21) as before the test moved to 30..41."""
    W, H = 640, 480
    sizes = (0.22 * 600 / 2.0, 0.22 * 600 / 1.8, 0.22 * 600 / 1.6)

    def scene(first):
        img = np.zeros((H, W), np.float32)
        ms = []
        for r in range(3):
            for c in range(4):
                centre = np.array([100 + 140 * c, 90 + 140 * r]) + rng.uniform(-5, 5, 2)
                Hm = homography(sizes[(r + c) % 3], centre, np.radians(rng.uniform(-2, 2)))
                add_marker(img, first + 4 * r + c, Hm)
                ms.append((first + 4 * r + c, Hm))
        return to8(finish(img)), ms

    def p640(over):
        return params(over, W)                # dltlab's perimeter limit there: 0.03 x 640 = 19 px

    mirror_ok = mirror_n = 0
    trace = None
    for first in (10, 30):
        missed = {k: Counter() for k in configs}
        alone = {k: Counter() for k in configs}
        depth_of, stops = {first + j: [] for j in range(12)}, []
        for _ in range(placements):
            img8, ms = scene(first)
            for k, over in configs.items():
                p = p640(over)
                det = cv2.aruco.ArucoDetector(DICT, p)
                got_all = sorted(i for _, i in _detect(det, img8))
                got = set(got_all)
                missed[k].update(i for i, _ in ms if i not in got)
                for i, Hm in ms:                               # each marker alone in the frame
                    one = np.zeros_like(img8)
                    c = apply_h(Hm, [[3, 3]])[0].astype(int)
                    sl = np.s_[max(c[1] - 70, 0):c[1] + 70, max(c[0] - 70, 0):c[0] + 70]
                    one[sl] = img8[sl]
                    if i not in {j for _, j in _detect(det, one)}:
                        alone[k][i] += 1
                if k == DLTLAB:
                    out, S, examined, got_m = mirror_detect(img8, p)
                    mirror_ok += sorted(i for i, _ in out) == got_all
                    mirror_n += 1
                    stop = max(c["depth"] for c, e in zip(S, examined) if e)
                    for i, Hm in ms:            # the shallowest candidate that reads as the marker's id
                        sq = apply_h(Hm, [[0, 0], [CELLS, 0], [CELLS, CELLS], [0, CELLS]])
                        d = [c["depth"] for c in S if np.linalg.norm(c["corners"].mean(axis=0) - sq.mean(axis=0))
                             < 0.1 * _mean_side(sq) and (mirror_identify(img8, c["corners"], p) or (-1,))[0] == i]
                        depth_of[i].append(min(d) if d else None)
                    stops.append(stop)
                    if trace is None and first == 10 and 21 not in got:
                        trace = (img8, ms, S, examined, got_m, p)
        print(f"  ids {first}..{first + 11}, {placements} placements: missed in the frame / missed alone")
        for k in configs:
            print(f"    {k:<22} {dict(sorted(missed[k].items())) or '-'}  /  {dict(sorted(alone[k].items())) or '-'}")
        print(f"    dltlab's settings: OpenCV stopped identifying after tree depth "
              f"{dict(sorted(Counter(stops).items()))} (depth: frames); the depth of each marker's shallowest "
              "candidate that reads as its id, per frame:")
        for i, ds in depth_of.items():
            print(f"      id {i:>2} ({''.join(map(str, marker_bits(i)[1:-1, 1:-1].astype(int).ravel()))}): "
                  + " ".join("-" if d is None else str(d) for d in ds))
    print(f"  the Python transcription of OpenCV 4.11's detectMarkers gives OpenCV's ids in "
          f"{mirror_ok}/{mirror_n} frames")
    if trace:
        img8, ms, S, examined, got_m, p = trace
        mid, Hm = ms[-1]
        sq = apply_h(Hm, [[0, 0], [CELLS, 0], [CELLS, CELLS], [0, CELLS]])
        side = float(np.linalg.norm(sq[1] - sq[0]))
        ex_depths = sorted({c["depth"] for c, e in zip(S, examined) if e})
        print(f"  one frame where id 21 ({side:.1f} px) is missed: {len(S)} candidates, tree depths "
              f"0..{max(c['depth'] for c in S)}, identification stopped after depth {ex_depths[-1]}; "
              "the candidates on id 21:")
        for c, e, g in zip(S, examined, got_m):
            q = c["corners"]
            if np.linalg.norm(q.mean(axis=0) - sq.mean(axis=0)) < side:
                dec = g if e else mirror_identify(img8, q, p)
                print(f"    side {np.linalg.norm(q - np.roll(q, 1, 0), axis=1).mean():6.1f} px  window {c['win']:>2}  "
                      f"depth {c['depth']}  examined {'yes' if e else 'no '}  reads as {dec[0] if dec else '-'}")


class TruthModel:
    """A stand-in for ``check.observe.CameraModel``: every marker predicted at its true
    centre plus a seeded offset of up to ``err_px``, with that bound (a camera known that
    well after the first pass's matches), and the black square's half side as its radius."""

    min_matches = 4

    def __init__(self, truth, side, err_px, rng):
        centres = np.array([c for _, c, _ in truth])
        ang = rng.uniform(0, 2 * np.pi, len(truth))
        off = err_px * np.sqrt(rng.uniform(0, 1, len(truth)))[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
        n = len(truth)
        self.pred = Prediction(centres + off, np.full(n, err_px), np.full(n, side / 2.0), np.full(n, side / 2.0),
                               source="the truth, offset")

    def predict(self, ids, uv):
        return self.pred


def predicted_sweep(sides, tilt, rng, err_px):
    """res[side] = dict(n, found, wrong, rms): ``detect_aruco`` with a TruthModel on frames
    of every id, fronto-parallel or tilted; ``rms`` of the found centres against the truth."""
    res = {}
    for side in sides:
        n = found = wrong = 0
        sq = []
        for img8, truth in frames(side, np.arange(N_IDS), rng, tilt):
            ids = [t[0] for t in truth]
            det = detect_aruco(img8.astype(np.float32) / 255.0, DICTIONARY, ids,
                               TruthModel(truth, side, err_px, rng))
            at = {t[0]: t[1] for t in truth}
            for i, uv in zip(det.ids, det.uv):
                d = float(np.linalg.norm(uv - at[i]))
                if d < side / 2:
                    found += 1
                    sq.append(d * d)
                else:
                    wrong += 1
            n += len(truth)
        res[side] = dict(n=n, alone=found, wrong=wrong, rms=float(np.sqrt(np.mean(sq))) if sq else float("nan"))
    return res


def predicted_case(rng, quick):
    """Section 7: the smallest marker ``detect_aruco`` finds when a camera model predicts it
    (``dltlab check``'s path): the crops around the predicted positions are upscaled."""
    err_px = 3.0
    sides = [8, 9, 10, 11, 12, 14, 16] if quick else list(range(6, 17))
    out = {}
    print(f"    predictions within {err_px:g} px; % found (wrong ids), centre RMS px against the truth")
    print("    side   " + "  ".join(f"{x:>13}" for x in sides))
    for tilt in (0, 60):
        res = predicted_sweep(sides, np.radians(tilt), rng, err_px)
        print(f"    {tilt:>2} deg  " + "  ".join(f"{100.0 * r['alone'] / r['n']:5.1f}%({r['wrong']}) {r['rms']:.3f}"
                                          for r in res.values()))
        out[tilt] = s_all(res)
        print(f"    tilt {tilt} deg: every id found from {out[tilt]} px")
    return out


def report(name, res_cfg, summary, tilt):
    """The lines under a table for one setting; fills summary[(name, tilt)]."""
    sa = s_all(res_cfg, "alone")
    floor, at = crowd_floor(res_cfg)
    summary[(name, tilt)] = sa, floor, at
    fails = "; ".join(f"at {x} px {dict(v)}" for x, v in first_failures(res_cfg).items())
    print(f"    {name}: S_all {sa} px; first to fail alone (id: times missed): {fails or '-'}")
    fa = [w for x in res_cfg for w in res_cfg[x]["alone_false"]]
    fc = [w for x in res_cfg for w in res_cfg[x]["crowd_false"]]
    above = [(m, i) for x in res_cfg if sa is not None and x >= sa for m, i, _ in res_cfg[x]["alone_false"]]
    crowd = f"lowest {floor:.1f}% found (at {at} px)" if floor is not None else "-"
    print(f"      wrong ids alone {len(fa)} {false_kinds(fa)}, at sides >= S_all {len(above)} {above}; "
          f"crowd {len(fc)} {false_kinds(fc)}; crowd at sides >= S_all: {crowd}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer sides and placements (about 35 s)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    t_start = time.perf_counter()
    q = a.quick

    def log(msg):
        if not q:
            print(msg, file=sys.stderr, flush=True)

    print(f"OpenCV {cv2.__version__}, {DICTIONARY}, {N_IDS} ids, frames {FRAME[1]} x {FRAME[0]}, blur {BLUR_PX} px, "
          f"rotation +-{MAX_ROT_DEG:g} deg, seed {a.seed}")
    print("settings (overrides of dltlab's detector parameters; minPerimeterPx: minMarkerPerimeterRate = that / the "
          "image's larger side):")
    for k, v in MAIN.items():
        print(f"  {k:<20} {v or '(none)'}   min perimeter {perimeter_px(v)} px in a 1920 px frame, "
              f"{perimeter_px(v, 640)} px in a 640 px one")

    print("\n1. checks")
    check_renderer(rng)

    print("\n2. one parameter at a time on top of perim19 (fronto-parallel, every id once per side, % found)")
    screen = {k: {**BASE, **v} for k, v in SCREEN.items()}
    res = sweep(screen, [11, 12, 13, 14, 15] if q else [10, 11, 12, 13, 14, 15, 16, 17], 0.0, 1, rng, log=log)
    sides = sorted(res["perim19"])
    print(f"    {'':<16} {'% found alone':^{6 * len(sides)}}  {'% found in the crowd':^{6 * len(sides)}}  wrong ids")
    print(f"    {'side px':<16} " + "".join(f"{x:>6}" for x in sides) + "  " + "".join(f"{x:>6}" for x in sides)
          + "  alone / crowd")
    for k in screen:
        r = res[k]
        print(f"    {k:<16} " + "".join(f"{100.0 * r[x]['alone'] / r[x]['n']:6.1f}" for x in sides) + "  "
              + "".join(f"{100.0 * r[x]['crowd'] / r[x]['n']:6.1f}" for x in sides)
              + f"  {sum(len(r[x]['alone_false']) for x in sides):>5} / {sum(len(r[x]['crowd_false']) for x in sides)}")

    summary = {}
    print("\n3. fronto-parallel: % found and wrong ids per black-square side (alone | crowd)")
    sides = list(range(12, 21)) + [24, 32, 40] if q else list(range(8, 41))
    res = sweep(MAIN, sides, 0.0, 1 if q else 2, rng, log=log)
    print_table(res)
    for k in MAIN:
        report(k, res[k], summary, 0)

    for tilt in (45, 60):
        print(f"\n4. tilted {tilt} deg: % found by the black square's shorter image side (alone | crowd)")
        two = {k: MAIN[k] for k in (DLTLAB, PROPOSED, "ppc8+perim48", "margin.25")}
        sides = [10, 11, 12, 13, 14, 16] if q else list(range(8, 21)) + [24, 28, 32, 40]
        res = sweep(two, sides, np.radians(tilt), 1, rng, log=log)
        print_table(res)
        for k in two:
            report(k, res[k], summary, tilt)

    print("\n5. larger markers (fronto-parallel, one placement): % found alone | crowd")
    two = {k: MAIN[k] for k in (DLTLAB, PROPOSED, "ppc8+perim48", "margin.25")}
    res = sweep(two, [64, 88] if q else [48, 64, 80, 84, 88, 92, 96, 128], 0.0, 1, rng, log=log)
    print_table(res)
    for k in two:
        fa = [(x, m, i, round(r, 2)) for x in res[k] for m, i, r in res[k][x]["alone_false"]]
        print(f"    {k}: wrong ids alone (side, marker, id read, quad side / square side): {fa}")

    print("\n6. the known case: marker 21 in the bottom-right cell of a 640 x 480 layout")
    id21_case(rng, {DLTLAB: MAIN[DLTLAB], PROPOSED: MAIN[PROPOSED], "ppc8+perim48": MAIN["ppc8+perim48"],
                    "distRate.125": {"minMarkerDistanceRate": 0.125}},
              4 if q else 10)

    print("\n7. with a camera model's prediction (dltlab check): upscaled crops around the predicted markers")
    predicted = predicted_case(rng, q)

    print("\nsummary: S_all (every id found, alone, at every side from it to 40 px); in the crowd, the lowest % "
          "found at those sides")
    for (k, tilt), (sa, floor, at) in summary.items():
        crowd = f"{floor:.1f}% at {at} px" if floor is not None else "-"
        print(f"  {k:<20} tilt {tilt:>2} deg: S_all {sa} px, crowd {crowd}")
    print(f"({time.perf_counter() - t_start:.0f} s)")
    p_fronto = summary[(PROPOSED, 0)][0]
    p_60 = summary[(PROPOSED, 60)][0]
    print(f"opencv_ppc4_min_marker_side_px={p_fronto} opencv_ppc4_min_marker_side_px_tilt60={p_60}")
    print(f"min_marker_side_px_tilt60={summary[(DLTLAB, 60)][0]}")
    print(f"predicted_min_marker_side_px={predicted[0]} predicted_min_marker_side_px_tilt60={predicted[60]}")
    print(f"min_marker_side_px={summary[(DLTLAB, 0)][0]}")


if __name__ == "__main__":
    main()
