"""Detection on target fields nobody tuned it for: random fields, rendered, matched.

Each field is drawn from the seed, in turn: 50-300 discs or 50-150 ArUco markers, laid
out in image space and back-projected onto 2-5 ground levels, or 2-4 ChArUco boards side
by side, each facing the camera within 35 degrees; a view up to 60 degrees oblique to
the field, a camera with cx != cy, an offset principal point and (for one field in four)
skew through the OSL camera, and an approximate camera drawn up to the tolerance (3 deg
in each angle, 5 % of the object distance in position, 2 % in c). Every field is rendered
with Cycles and its targets detected and matched as ``dltlab check`` does
(``check.observe.detect_targets``), then compared with the true projections.

A ChArUco corner is usable when its alignment patch lies on the image and no nearer
board's image overlaps it (the boards are side by side, but tilted boards can reach over
the next one's margin). A disc or marker is *usable* when its image lies fully in the frame (with a 2 px
margin) and every other target's image is at least 1.5 of its diameters away (edge to edge, the images taken
as circles of their largest radius); a disc's image must also be at least 2 px across its
minor axis (``correspondence.MIN_SEMI_MINOR_PX``: one seen nearly edge-on has no reliable
centroid), and a marker's black square at least ``aruco.MIN_DECODED_SIDE_PX`` across at its
narrowest (the minor axis of its inscribed circle's image): the smallest from which every id
is read, measured by ``benchmarks/aruco_min_size.py`` (section 7), the limit the issue asked
to state where a marker cannot be read. A match is *wrong* when the detection lies more than
WRONG_PX from its target's true projection. The last line is
``wrong_matches=W matched_usable=F`` (goals: W = 0, F >= 0.99). The columns ``apart`` and
``m_apart`` count, beside them, the targets that pass every rule but the clearance (their
images merely apart), and how many of those were matched: the crowded part of each field,
which the clearance rule leaves out of F. A run with the default arguments writes the
per-kind table into docs/benchmarks/detection.md (``_docs.write_table``).

After those fields come ``--occluded`` fields whose targets hide each other
(``make_occluded_field``): markers or discs on a grid laid out on the ground, on 3-5
levels, seen 20-60 degrees oblique, half of them with the approximation off by the full
tolerance on all three errors at once. ``hidden`` counts the targets a nearer one's image
overlaps (from the true camera), and ``m_hidden`` how many of those were matched anyway
(a partly hidden target's centre is biased: the goal is 0); ``front`` counts the targets
that hide part of one behind them and are not hidden themselves, ``m_front`` how many of
those were matched (their windows masked). ``rms_px`` is the matched targets' RMS error
against the truth (for discs against their image ellipse's centre: the eccentricity is
corrected later, by the check's analysis).

    python benchmarks/detection_suite.py [--fields 30] [--occluded 10] [--seed 0] [--samples 16]
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dltlab import boards, fields, scene_file, target_geometry
from dltlab.core import Eop, Iop, opk_from_rotation, rotation_from_opk
from dltlab.core.dlt import dlt_from_orientation
from dltlab.core.frames import project_to_pixels
from dltlab.core.targets import disc_image_ellipses
from dltlab.dataset.poses import look_at
from dltlab.detect.aruco import MIN_DECODED_SIDE_PX
from dltlab.detect.charuco import CORNER_PATCH_SQUARES
from dltlab.detect.correspondence import MIN_SEMI_MINOR_PX

WRONG_PX = 2.0
USABLE_GAP_DIAMETERS = 1.5
FRAME_MARGIN_PX = 2.0
SIZES = [(1280, 960), (1600, 1200), (1920, 1280)]


def charuco_targets(rng, iop, eop, W, H, pitch, dist):
    """2-4 boards side by side in the image, each facing the camera within 35 degrees."""
    n = int(rng.integers(2, 5))
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    sx, sy = int(rng.integers(5, 10)), int(rng.integers(4, 8))
    cell = (W / cols, H / rows)
    span_px = 0.75 * min(cell[0] / sx, cell[1] / sy) * sx     # the board's width in the image, about
    square = span_px / sx * dist / (iop.cx / pitch)
    out = []
    for k in range(n):
        r, c = divmod(k, cols)
        uv = np.array([[(c + 0.5) * cell[0], (r + 0.5) * cell[1]]])
        centre = fields.back_project(uv, [dist], iop, eop, W, H, pitch, plane="depth")[0]
        # a camera at the board looking at ours has its z axis away from ours: as the board's z
        # (into the board) must be for its printed face (-z) to face the camera
        R = look_at(centre, eop.centre, [0, 0, 1])
        tilt = np.radians(rng.uniform(-35, 35, 2))
        Rb = R @ rotation_from_opk(tilt[0], tilt[1], rng.uniform(-0.3, 0.3))
        w, ph, ka = (float(np.degrees(x)) for x in opk_from_rotation(Rb))
        b = {"squares_x": sx, "squares_y": sy, "square": float(square), "marker": float(0.74 * square),
             "pose": {"X": 0.0, "Y": 0.0, "Z": 0.0, "omega_deg": w, "phi_deg": ph, "kappa_deg": ka}}
        off = boards.to_ground(b, [[sx * square / 2, sy * square / 2]])[0]
        b["pose"].update(X=float(centre[0] - off[0]), Y=float(centre[1] - off[1]), Z=float(centre[2] - off[2]))
        out.append(b)
    return {"kind": "charuco", "dictionary": "DICT_4X4_250", "boards": out}, n


def make_field(rng, index, samples):
    """A random scene dict (see the module docstring) and a short description."""
    kind = ("disc", "aruco", "charuco")[index % 3]
    W, H = SIZES[rng.integers(len(SIZES))]
    pitch = float(rng.uniform(0.004, 0.01))
    fov = np.radians(rng.uniform(40, 65))
    c = 0.5 * W * pitch / np.tan(fov / 2)
    alpha = float(rng.choice([-0.002, 0.002])) if index % 4 == 3 else 0.0
    iop = Iop(float(rng.uniform(-0.03, 0.03) * W * pitch), float(rng.uniform(-0.03, 0.03) * H * pitch),
              c, c * float(rng.uniform(0.99, 1.01)), alpha)
    tilt = float(rng.uniform(0, 60))
    dist = float(rng.uniform(20, 60))
    eop = Eop.from_degrees(0.0, -dist * np.sin(np.radians(tilt)), dist * np.cos(np.radians(tilt)),
                           tilt, float(rng.uniform(-5, 5)), float(rng.uniform(-180, 180)))
    n = int(rng.integers(50, 301)) if kind == "disc" else int(rng.integers(50, 151))
    cols = max(2, int(round(np.sqrt(n * W / H))))
    rows = max(2, int(np.ceil(n / cols)))
    step = (0.84 * W / cols, 0.84 * H / rows)
    uv = fields.grid_px(cols, rows, (0.08 * W + step[0] / 2, 0.08 * H + step[1] / 2), step,
                        (0.25 * step[0], 0.25 * step[1]), rng)[:n]
    n_levels = int(rng.integers(2, 6))   # a scene file refuses a single (planar) level: the 11-parameter DLT
    heights = np.linspace(0.0, 0.25 * dist * np.cos(np.radians(tilt)), n_levels)
    levels = heights[rng.integers(n_levels, size=n)]
    X = fields.back_project(uv, levels, iop, eop, W, H, pitch)
    f_px = c / pitch
    image_size_px = float(rng.uniform(8, 18)) if kind == "disc" else float(rng.uniform(22, 34))
    size = image_size_px * dist / f_px
    approx_angle = float(rng.uniform(0, 3))
    approx_pos = float(rng.uniform(0, 0.05)) * dist
    approx_focal = float(rng.uniform(0, 0.02))
    data = {
        "name": f"suite-{index:02d}",
        "camera": {"xp_mm": iop.xp, "yp_mm": iop.yp, "cx_mm": iop.cx, "cy_mm": iop.cy, "alpha_rad": alpha,
                   "X0": eop.X0, "Y0": eop.Y0, "Z0": eop.Z0, "omega_deg": tilt,
                   "phi_deg": float(np.degrees(eop.phi_rad)), "kappa_deg": float(np.degrees(eop.kappa_rad)),
                   "width_px": int(W), "height_px": int(H), "pixel_pitch_mm": pitch},
        "targets": {"kind": kind, "size": size, "normal": [0.0, 0.0, 1.0],
                    "points": fields.points_json(X, first_id=0)},
        "render": {"engine": "CYCLES", "samples": samples, "seed": 0},
        "approximate": {"angle_deg": approx_angle, "position": approx_pos, "focal_fraction": approx_focal,
                        "seed": index},
    }
    if kind == "aruco":
        data["targets"]["dictionary"] = "DICT_4X4_250"
    if kind == "charuco":
        data["targets"], n_levels = charuco_targets(rng, iop, eop, W, H, pitch, dist)
        n = sum(boards.corner_count(b) for b in data["targets"]["boards"])
    desc = (f"{kind:7} n={n:3d} levels={n_levels} tilt={tilt:4.1f}deg alpha={alpha:+.3f} "
            f"approx {approx_angle:.1f}deg/{100 * approx_pos / dist:.1f}%/{100 * approx_focal:.1f}%")
    return data, desc


OCCLUDED_KINDS = ("aruco", "disc")


def make_occluded_field(rng, index, samples):
    """A field whose targets hide each other in the image: a grid laid out *on the ground*
    (not in image space), every target on one of 3-5 levels, seen 20-60 degrees from the
    field's normal; in every other field the approximation is off by the full tolerance
    on all three errors at once (3 deg in each angle, 5 % of the distance, 2 % in c)."""
    kind = OCCLUDED_KINDS[index % 2]
    W, H = SIZES[rng.integers(len(SIZES))]
    pitch = float(rng.uniform(0.004, 0.01))
    fov = np.radians(rng.uniform(40, 65))
    c = 0.5 * W * pitch / np.tan(fov / 2)
    iop = Iop(float(rng.uniform(-0.03, 0.03) * W * pitch), float(rng.uniform(-0.03, 0.03) * H * pitch),
              c, c * float(rng.uniform(0.99, 1.01)), 0.0)
    f_px = c / pitch
    tilt = float(rng.uniform(20, 60))
    dist = float(rng.uniform(2, 6))
    image_px = float(rng.uniform(26, 40)) if kind == "aruco" else float(rng.uniform(10, 22))
    size = image_px * dist / f_px
    # a marker with its quiet zone (DICT_4X4: 6 cells and one each side)
    extent = size * ((6 + 2 * target_geometry.QUIET_CELLS) / 6 if kind == "aruco" else 1.0)
    spacing = extent * float(rng.uniform(1.2, 1.8))           # apart on their own level
    # the field spans about the frame's width at the field's distance, less along the tilt
    half_w = 0.42 * W * pitch * dist / c
    half_h = 0.42 * H * pitch * dist / c / max(np.cos(np.radians(tilt)), 0.5)
    gx = np.arange(-half_w, half_w + 1e-9, spacing)
    gy = np.arange(-half_h, half_h + 1e-9, spacing)
    X, Y = (a.ravel() for a in np.meshgrid(gx, gy))
    n_levels = int(rng.integers(3, 6))
    heights = np.linspace(0.0, float(rng.uniform(1.0, 3.0)) * spacing * (n_levels - 1), n_levels)
    Z = heights[rng.integers(n_levels, size=len(X))]
    k = rng.permutation(len(X))[: (250 if kind == "aruco" else 300)]    # DICT_4X4_250 has 250 ids
    pts = np.column_stack([X[k], Y[k], Z[k]])
    kappa = float(rng.uniform(-180, 180))
    eop = Eop.from_degrees(0.0, -dist * np.sin(np.radians(tilt)), dist * np.cos(np.radians(tilt)) + heights[-1] / 2,
                           tilt, float(rng.uniform(-5, 5)), kappa)
    proj = project_to_pixels(pts, iop, eop, W, H, pitch)
    inside = proj.in_front & (proj.uv[:, 0] > -50) & (proj.uv[:, 0] < W + 50) & (proj.uv[:, 1] > -50) \
        & (proj.uv[:, 1] < H + 50)
    pts = pts[inside]
    full = index % 4 < 2
    approx = (3.0, 0.05, 0.02) if full else (float(rng.uniform(0, 3)), float(rng.uniform(0, 0.05)),
                                              float(rng.uniform(0, 0.02)))
    data = {
        "name": f"occluded-{index:02d}",
        "camera": {"xp_mm": iop.xp, "yp_mm": iop.yp, "cx_mm": iop.cx, "cy_mm": iop.cy, "alpha_rad": 0.0,
                   "X0": eop.X0, "Y0": eop.Y0, "Z0": eop.Z0, "omega_deg": tilt,
                   "phi_deg": float(np.degrees(eop.phi_rad)), "kappa_deg": kappa,
                   "width_px": int(W), "height_px": int(H), "pixel_pitch_mm": pitch},
        "targets": {"kind": kind, "size": size, "normal": [0.0, 0.0, 1.0],
                    "points": fields.points_json(pts, first_id=0)},
        "render": {"engine": "CYCLES", "samples": samples, "seed": 0},
        "approximate": {"angle_deg": approx[0], "position": approx[1] * dist, "focal_fraction": approx[2],
                        "seed": index},
    }
    if kind == "aruco":
        data["targets"]["dictionary"] = "DICT_4X4_250"
    desc = (f"{kind:7} n={len(pts):3d} levels={n_levels} tilt={tilt:4.1f}deg ground grid"
            f" approx {approx[0]:.1f}deg/{100 * approx[1]:.1f}%/{100 * approx[2]:.1f}%"
            + (" (all full)" if full else ""))
    return data, desc


def hidden(sc):
    """((N,) bool the targets a nearer one's image overlaps, (N,) bool the others whose image
    overlaps one behind them), from the true camera: the footprints of ``check.observe``
    (each marker with its quiet zone, each disc, each ChArUco corner's patch against the
    boards) under the camera Blender renders, with no error bound."""
    from dltlab.check.observe import CameraModel
    from dltlab.detect.occlusion import overlaps

    fp = CameraModel(sc, eop0=sc.eop, iop0=sc.iop).footprints_at(sc.eop)
    over = overlaps(fp)
    hid = np.array([any(o.order == "front" and o.covered > 0 for o in v) for v in over], bool)
    front = np.array([any(o.order == "behind" and o.covered > 0 for o in v) for v in over], bool) & ~hid
    return hid, front


def centroid_truth(sc, uv_true):
    """Where an unbiased detector puts each target: a marker's centre at its true
    projection; a disc's intensity centroid at its image ellipse's centre, the true
    projection plus the eccentricity (which the check corrects after matching)."""
    if sc.target_kind != "disc":
        return uv_true
    from dltlab.core.targets import eccentricity

    ecc = eccentricity(dlt_from_orientation(sc.iop, sc.eop), sc.points, sc.target_normals(), sc.target_size / 2)
    return uv_true + ecc / sc.pitch_mm * np.array([1.0, -1.0])


def usable(sc):
    """(usable, true pixels, separate), from the true camera: the module docstring's usable
    targets (N,) bool, and those that pass every rule but the 1.5 diameters of clearance
    (their images only apart: a crowded field's test)."""
    proj = project_to_pixels(sc.points, sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm)
    if sc.target_kind == "charuco":   # a corner needs its alignment patch on the image
        d = np.linalg.norm(sc.eop.centre - sc.points, axis=1)
        r = CORNER_PATCH_SQUARES * sc.target_size * sc.iop.cx / d / sc.pitch_mm
        uv = proj.uv
        ok = proj.in_front & (uv[:, 0] - r >= 0) & (uv[:, 1] - r >= 0) & (uv[:, 0] + r <= sc.width_px - 1) \
            & (uv[:, 1] + r <= sc.height_px - 1)
        return ok, uv, ok
    if sc.target_kind == "disc":
        _, ax = disc_image_ellipses(dlt_from_orientation(sc.iop, sc.eop), sc.points, sc.target_normals(),
                                    sc.target_size / 2)
        r = ax[:, 0] / sc.pitch_mm
        thick = ax[:, 1] / sc.pitch_mm >= MIN_SEMI_MINOR_PX
    else:   # the black square's half diagonal, quiet zone included (1 of 6 cells each side)
        d = np.linalg.norm(sc.eop.centre - sc.points, axis=1)
        r = target_geometry.marker_extent(sc) / np.sqrt(2) * sc.iop.cx / d / sc.pitch_mm
        _, ax = disc_image_ellipses(dlt_from_orientation(sc.iop, sc.eop), sc.points, sc.target_normals(),
                                    sc.target_size / 2)
        thick = 2 * ax[:, 1] / sc.pitch_mm >= MIN_DECODED_SIDE_PX
    uv = proj.uv
    ok = proj.in_front & (uv[:, 0] - r >= FRAME_MARGIN_PX - 0.5) & (uv[:, 1] - r >= FRAME_MARGIN_PX - 0.5) \
        & (uv[:, 0] + r <= sc.width_px - 0.5 - FRAME_MARGIN_PX) & (uv[:, 1] + r <= sc.height_px - 0.5 - FRAME_MARGIN_PX)
    gap = np.linalg.norm(uv[:, None] - uv[None], axis=-1) - r[:, None] - r[None]
    np.fill_diagonal(gap, np.inf)
    gap = np.where(np.isnan(gap), np.inf, gap)
    return ok & thick & (gap.min(axis=1) >= USABLE_GAP_DIAMETERS * 2 * r), uv, ok & thick & (gap.min(axis=1) > 0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fields", type=int, default=30)
    ap.add_argument("--occluded", type=int, default=10, help="fields whose targets hide each other, after the others")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--only", type=int, nargs="*", help="run only these field numbers")
    a = ap.parse_args(argv)
    if a.fields < 0 or a.occluded < 0 or a.fields + a.occluded < 1 or a.samples < 1:
        print("detection_suite: --fields and --occluded must be >= 0 (one field at least), --samples >= 1",
              file=sys.stderr)
        return 2
    from dltlab.blender import build, render
    from dltlab.check.observe import detect_targets
    from dltlab.detect import read_image

    total_usable = total_matched_usable = total_wrong = 0
    per_kind = {}
    fields_per_kind = {}     # for the docs table's "(N fields)"
    print(f"{'field':<12} {'description':<84} {'declared':>8} {'usable':>6} {'matched':>7} {'m_usable':>8} "
          f"{'apart':>6} {'m_apart':>8} {'hidden':>6} {'m_hidden':>8} {'front':>6} {'m_front':>7} {'wrong':>5} "
          f"{'rms_px':>7} {'s':>5}")
    with tempfile.TemporaryDirectory() as tmp:
        for f in range(a.fields + a.occluded):
            if a.only and f not in a.only:
                continue
            rng = np.random.default_rng([a.seed, f])
            if f < a.fields:
                data, desc = make_field(rng, f, a.samples)
            else:
                data, desc = make_occluded_field(rng, f - a.fields, a.samples)
            sc = scene_file.validate(data, data["name"])
            t = time.perf_counter()
            bscene, _ = build.fresh_scene(sc)
            png = Path(tmp) / f"{f:02d}.png"
            render.render_still(bscene, png)
            det, _ = detect_targets(sc, read_image(png))
            ok, uv_true, apart = usable(sc)
            hid, front = hidden(sc)
            if sc.target_kind == "charuco":     # a corner a nearer board partly hides is no usable one
                ok, apart = ok & ~hid, apart & ~hid
            index = {pid: k for k, pid in enumerate(sc.ids)}
            aim = centroid_truth(sc, uv_true)
            err = np.array([np.linalg.norm(u - aim[index[i]]) for i, u in zip(det.ids, det.uv)])
            wrong = int((err > WRONG_PX).sum())
            rms = float(np.sqrt(np.mean(err[err <= WRONG_PX] ** 2))) if len(err) else float("nan")
            matched = set(det.ids)
            m_usable = sum(1 for k, pid in enumerate(sc.ids) if ok[k] and pid in matched)
            m_apart = sum(1 for k, pid in enumerate(sc.ids) if apart[k] and pid in matched)
            m_hidden = sum(1 for k, pid in enumerate(sc.ids) if hid[k] and pid in matched)
            m_front = sum(1 for k, pid in enumerate(sc.ids) if front[k] and pid in matched)
            total_usable += int(ok.sum())
            total_matched_usable += m_usable
            total_wrong += wrong
            family = sc.target_kind + (", occluded" if f >= a.fields else "")
            t_kind = per_kind.setdefault(family, np.zeros(9, int))
            fields_per_kind[family] = fields_per_kind.get(family, 0) + 1
            t_kind += [int(ok.sum()), m_usable, int(apart.sum()), m_apart, int(hid.sum()), m_hidden,
                       int(front.sum()), m_front, wrong]
            print(f"{data['name']:<12} {desc:<84} {len(sc.ids):8d} {int(ok.sum()):6d} {len(det.ids):7d} "
                  f"{m_usable:8d} {int(apart.sum()):6d} {m_apart:8d} {int(hid.sum()):6d} {m_hidden:8d} "
                  f"{int(front.sum()):6d} {m_front:7d} {wrong:5d} {rms:7.4f} {time.perf_counter() - t:5.1f}",
                  flush=True)
    for kind, (u, mu, ap_, ma, h, mh, fr, mf, w) in per_kind.items():
        print(f"{kind}: usable {u}, matched {mu}; apart {ap_}, matched {ma}; hidden {h}, matched {mh}; "
              f"in front {fr}, matched {mf}; wrong {w}")
    frac = total_matched_usable / total_usable if total_usable else float("nan")
    print(f"wrong_matches={total_wrong} matched_usable={frac:.4f}")
    from _docs import documented_run, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a):
        write_table("benchmarks/detection", "detection-suite", docs_table(per_kind, fields_per_kind))
    return 0


KIND_LABELS = {"disc": "discs", "charuco": "ChArUco corners", "aruco": "ArUco markers"}
KIND_ORDER = ["disc", "charuco", "aruco", "aruco, occluded", "disc, occluded"]


def docs_table(per_kind, fields_per_kind):
    """The per-kind lines as docs/benchmarks/detection.md shows them (the wrong matches,
    all 0 there, are in the last line)."""
    from _docs import markdown_table

    rows = []
    for kind in sorted(per_kind, key=lambda k: KIND_ORDER.index(k) if k in KIND_ORDER else len(KIND_ORDER)):
        base, _, occluded = kind.partition(", ")
        label = KIND_LABELS.get(base, base) + (f", {occluded}" if occluded else "")
        rows.append([f"{label} ({fields_per_kind[kind]} fields)", *(int(x) for x in per_kind[kind][:8])])
    return markdown_table(["kind", "usable", "matched", "apart", "matched", "hidden", "matched", "in front",
                           "matched"], rows)


if __name__ == "__main__":
    sys.exit(main())
