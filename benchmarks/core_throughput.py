"""Batched DLT estimate + decomposition against cv2.decomposeProjectionMatrix.

Generates M random cameras (IOP with skew, EOP anywhere) with 12 exact image points each,
then times, in one run:
  ours  estimate_dlt_batch (normalized L12 = 1 estimate) + decompose(closed form), all M;
  cv2   cv2.decomposeProjectionMatrix on each camera's true P, one call per camera in a
        Python loop (decomposition alone, no estimation).
It prints both times, the maximum relative differences of K, R and the perspective
centre, and as its last line speedup_vs_cv2=<cv2 time per camera / ours per camera>.
A run with the default arguments then writes the projection and intersection table into
docs/benchmarks/core.md (``_docs.write_table``).

Before that last line, two more comparisons, each timed against cv2 in the same run
(interleaved, best of --repeat), in points per second:
  projection    core.project with a Brown-Conrady Distortion, one call per camera over
                all points, against cv2.projectPoints, one call per camera over the same
                points (cv2's fastest use; its Jacobian output is part of every call);
                results compared in pixels.
  intersection  core.intersection.intersect_batch (linear start + Gauss-Newton on the
                image residuals) of noisy 2-camera observations from DLT cameras, against
                cv2.triangulatePoints on the same P and pixels, one call for all points.
                cv2's is the linear (algebraic) solution only, so the two differ by the
                refinement; they are compared on exact data (equal to 1e-9 relative).
  intersection with distortion  the same from 2 orientation cameras with Brown-Conrady
                distortion, against cv2's pipeline: undistortPoints (its default, 5
                fixed-point iterations: inexact for strong lenses) or undistortPointsIter
                (converged), then triangulatePoints; the error of each on exact data.

    python benchmarks/core_throughput.py [--cameras 100000] [--repeat 7]
                                         [--proj-points 200000] [--tri-points 200000]
"""

import argparse
import os
import re
import time

import cv2
import numpy as np

from dltlab.core import Eop, Iop, calibration_matrix, decompose, estimate_dlt_batch, project, rotation_from_opk
from dltlab.core.distortion import Distortion
from dltlab.core.dlt import dlt_from_kr, dlt_matrix
from dltlab.core.frames import comparator_to_pixel, opencv_camera
from dltlab.core.intersection import Camera, intersect_batch

W_PX, H_PX, PITCH = 1920, 1080, 0.006  # the projection and intersection scenes' pixel grid (mm)


def make_cameras(M, n, rng):
    c = rng.uniform(20, 200, M)
    K = calibration_matrix(rng.uniform(-0.2, 0.2, M) * c, rng.uniform(-0.2, 0.2, M) * c,
                           c * rng.uniform(0.9, 1.1, M), c * rng.uniform(0.9, 1.1, M),
                           rng.uniform(-0.01, 0.01, M))
    R = rotation_from_opk(rng.uniform(-np.pi, np.pi, M), rng.uniform(-1.4, 1.4, M),
                          rng.uniform(-np.pi, np.pi, M))
    X0 = rng.uniform(-500, 500, (M, 3))
    v = np.stack([rng.uniform(-0.5, 0.5, (M, n)), rng.uniform(-0.5, 0.5, (M, n)), -np.ones((M, n))], -1)
    v *= rng.uniform(50, 150, (M, n, 1))
    XYZ = X0[:, None, :] + v @ np.swapaxes(R, 1, 2)
    L = dlt_from_kr(K, R, X0)
    P = dlt_matrix(L)
    h = XYZ @ np.swapaxes(P[:, :, :3], 1, 2) + P[:, None, :, 3]
    return XYZ, h[..., :2] / h[..., 2:], P


def ours(XYZ, xy, threads=None):
    L = estimate_dlt_batch(XYZ, xy, threads=threads)
    return decompose(L, "closed_form", XYZ=XYZ, threads=threads)


def with_cv2(P):
    out = []
    for Pi in P:
        out.append(cv2.decomposeProjectionMatrix(Pi)[:3])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cameras", type=int, default=100_000)
    ap.add_argument("--points", type=int, default=12)
    ap.add_argument("--repeat", type=int, default=7, help="best of this many interleaved timed runs")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--proj-points", type=int, default=200_000, help="points projected per camera")
    ap.add_argument("--tri-points", type=int, default=200_000, help="points intersected from 2 cameras")
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    XYZ, xy, P = make_cameras(a.cameras, a.points, rng)

    # interleaved, so that both see the same machine (this one is a shared VM), best of each
    t_serial, t_ours, t_cv = [], [], []
    for _ in range(a.repeat):
        t_serial.append(_timed(ours, XYZ, xy, 1)[0])
        t_ours.append(_timed(ours, XYZ, xy)[0])
        t_cv.append(_timed(with_cv2, P)[0])
    t_serial, t_ours, t_cv = min(t_serial), min(t_ours), min(t_cv)
    _, d = _timed(ours, XYZ, xy)
    _, cv = _timed(with_cv2, P)

    K_cv = np.array([k / k[2, 2] for k, _, _ in cv])
    R_cv = np.array([r for _, r, _ in cv])
    C_cv = np.array([(c[:3] / c[3]).ravel() for _, _, c in cv])
    # cv2 gives K a positive diagonal where it can; ours has the slides' signs (K F, F R^T).
    F = np.sign(np.diagonal(K_cv, axis1=1, axis2=2)) * np.sign(np.diagonal(d.K, axis1=1, axis2=2))
    K_ours = d.K * F[:, None, :]
    Rt_ours = F[:, :, None] * np.swapaxes(d.R, 1, 2)
    dK = (np.abs(K_ours - K_cv).max(axis=(1, 2)) / np.abs(K_cv).max(axis=(1, 2))).max()
    dR = np.abs(Rt_ours - R_cv).max()
    dC = (np.abs(d.X0 - C_cv).max(axis=1) / np.linalg.norm(C_cv, axis=1)).max()

    M = a.cameras
    print(f"cameras: {M}, points per camera: {a.points}, best of {a.repeat}")
    print(f"ours, 1 thread (batched estimate + closed-form decomposition): {t_serial:.3f} s, "
          f"{1e6 * t_serial / M:.2f} us/camera, speedup {t_cv / t_serial:.2f}")
    print(f"ours, {os.cpu_count()} threads (the default): {t_ours:.3f} s, {1e6 * t_ours / M:.2f} us/camera")
    print(f"cv2.decomposeProjectionMatrix loop (decomposition only): {t_cv:.3f} s, {1e6 * t_cv / M:.2f} us/camera")
    print(f"max relative difference: K {dK:.2e}, R {dR:.2e}, perspective centre {dC:.2e}")
    ok = max(dK, dR, dC) <= 1e-9
    print(f"results equal to 1e-9 relative: {'yes' if ok else 'NO'}")
    lines = [projection_line(a.proj_points, a.repeat, rng), intersection_line(a.tri_points, a.repeat, rng),
             distorted_intersection_line(a.tri_points, a.repeat, rng)]     # (ok, the docs table's rows)
    ok &= all(line_ok for line_ok, _ in lines)
    print(f"speedup_vs_cv2={t_cv / t_ours:.2f}")
    from _docs import documented_run, markdown_table, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a):
        write_table("benchmarks/core", "core-batches", markdown_table(
            ["batch", "dltlab points/s", "cv2 points/s", "speedup"], [r for _, rows in lines for r in rows]))
    return 0 if ok else 1


def _g(x):
    """3 significant digits as the docs print them: 1.35e7, 9.8e5."""
    return re.sub(r"e\+0*(\d)", r"e\1", f"{x:.3g}")


def scene_cameras(rng, n_cams=2):
    """Cameras (alpha = 0: cv2.projectPoints ignores skew) 4 to 6 m from a 2 m cube of points."""
    cams = []
    for k in range(n_cams):
        az = k * np.pi / 2 + rng.uniform(-0.3, 0.3)
        C = np.array([5 * np.cos(az), 5 * np.sin(az), rng.uniform(0.5, 1.5)])
        z = C / np.linalg.norm(C)
        x = np.cross([0.0, 0.0, 1.0], z)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        c = rng.uniform(6, 9)
        iop = Iop(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), c, c * rng.uniform(0.995, 1.005))
        eop = Eop(*C.tolist(), np.arctan2(-R[1, 2], R[2, 2]), np.arcsin(R[0, 2]), np.arctan2(-R[0, 1], R[0, 0]))
        cams.append((iop, eop))
    return cams


def projection_line(n, repeat, rng):
    """core.project with distortion against cv2.projectPoints, 2 cameras of n points each."""
    cams = scene_cameras(rng)
    dists = [Distortion(-0.12, 0.03, 0.0008, -0.0006, -0.004), Distortion(0.06, -0.01, -0.0004, 0.0003)]
    XYZ = rng.uniform(-1, 1, (n, 3))
    cv_args = []
    for (iop, eop), d in zip(cams, dists):
        K, R, t = opencv_camera(iop, eop, W_PX, H_PX, PITCH)
        cv_args.append((cv2.Rodrigues(R)[0], t, K, d.opencv()))

    def ours():
        return [project(XYZ, iop, eop, d).xy for (iop, eop), d in zip(cams, dists)]

    def with_cv2():
        return [cv2.projectPoints(XYZ, *args)[0].reshape(-1, 2) for args in cv_args]

    t_o, t_c = [], []
    for _ in range(repeat):
        t_o.append(_timed(ours)[0])
        t_c.append(_timed(with_cv2)[0])
    xy, uv_cv = ours(), with_cv2()
    d_px = max(np.abs(comparator_to_pixel(x, W_PX, H_PX, PITCH) - u).max() for x, u in zip(xy, uv_cv))
    m = 2 * n
    print(f"projection with distortion, 2 cameras x {n} points, best of {repeat}: ours {m / min(t_o):.3g} "
          f"points/s, cv2.projectPoints {m / min(t_c):.3g} points/s, speedup {min(t_c) / min(t_o):.2f}, "
          f"max difference {d_px:.1e} px")
    row = [f"projection with distortion (2 cameras × {n:,} points)", _g(m / min(t_o)),
           f"{_g(m / min(t_c))} (`projectPoints`)", f"{min(t_c) / min(t_o):.2f}"]
    return bool(d_px <= 1e-6), [row]


def intersection_line(n, repeat, rng):
    """intersect_batch (refined) against cv2.triangulatePoints (linear), 2 DLT cameras."""
    cams = scene_cameras(rng)
    XYZ = rng.uniform(-1, 1, (n, 3))
    P, uv_exact = [], []
    for iop, eop in cams:
        K, R, t = opencv_camera(iop, eop, W_PX, H_PX, PITCH)
        Pk = K @ np.column_stack([R, t])
        P.append(Pk / Pk[2, 3])
        uv_exact.append(comparator_to_pixel(project(XYZ, iop, eop).xy, W_PX, H_PX, PITCH))
    uv = [u + rng.normal(0, 0.5, u.shape) for u in uv_exact]
    # pixel rows grow downwards with a right-handed ground frame: a reflected DLT in core's terms
    dlt_cams = [Camera.from_dlt(Pk.reshape(-1)[:11], reflected=True) for Pk in P]
    pi = np.tile(np.arange(n), 2)
    ci = np.repeat([0, 1], n)

    def ours(obs):
        return intersect_batch(dlt_cams, pi, ci, np.concatenate(obs))

    def with_cv2(obs):
        Xh = cv2.triangulatePoints(P[0], P[1], obs[0].T, obs[1].T)
        return (Xh[:3] / Xh[3]).T

    t_o, t_c = [], []
    for _ in range(repeat):
        t_o.append(_timed(ours, uv)[0])
        t_c.append(_timed(with_cv2, uv)[0])
    res, X_cv = ours(uv), with_cv2(uv)
    exact_o, exact_c = ours(uv_exact).XYZ, with_cv2(uv_exact)
    d_exact = max(np.abs(exact_o - XYZ).max(), np.abs(exact_c - XYZ).max()) / np.abs(XYZ).max()
    rms_cv = np.sqrt(np.mean([((u - _dlt_px(Pk, X_cv)) ** 2).sum(1) for u, Pk in zip(uv, P)], axis=0))
    print(f"intersection, 2 cameras x {n} points (0.5 px noise), best of {repeat}: ours (linear + Gauss-Newton, "
          f"{res.iterations} iterations) {n / min(t_o):.3g} points/s, cv2.triangulatePoints (linear only) "
          f"{n / min(t_c):.3g} points/s, speedup {min(t_c) / min(t_o):.2f}; reprojection RMS ours "
          f"{res.rms.mean():.4f} px, cv2 {rms_cv.mean():.4f} px; exact data: both within {d_exact:.1e} relative")
    row = [f"intersection, 2 DLT cameras, 0.5 px noise ({n:,} points)", _g(n / min(t_o)),
           f"{_g(n / min(t_c))} (`triangulatePoints`, linear only)", f"{min(t_c) / min(t_o):.2f}"]
    return bool(d_exact <= 1e-9 and res.converged.all() and (res.rms <= rms_cv * (1 + 1e-6)).all()), [row]


def distorted_intersection_line(n, repeat, rng):
    """intersect_batch with distortion (orientation cameras) against cv2's pipeline:
    undistort each camera's pixels (cv2.undistortPoints, its default 5 fixed-point
    iterations, and cv2.undistortPointsIter converged to 1e-12), then triangulatePoints."""
    cams = scene_cameras(rng)
    dists = [Distortion(-0.12, 0.03, 0.0008, -0.0006, -0.004), Distortion(0.06, -0.01, -0.0004, 0.0003)]
    XYZ = rng.uniform(-1, 1, (n, 3))
    cv, xy_exact, uv_exact = [], [], []
    for (iop, eop), d in zip(cams, dists):
        K, R, t = opencv_camera(iop, eop, W_PX, H_PX, PITCH)
        cv.append((K, d.opencv(), K @ np.column_stack([R, t])))
        xy_exact.append(project(XYZ, iop, eop, d).xy)
        uv_exact.append(comparator_to_pixel(xy_exact[-1], W_PX, H_PX, PITCH))
    noise = [rng.normal(0, 0.5, u.shape) for u in uv_exact]
    uv = [u + e for u, e in zip(uv_exact, noise)]
    xy = [x + e * [PITCH, -PITCH] for x, e in zip(xy_exact, noise)]     # the same noise, image units
    ours_cams = [Camera.from_orientation(iop, eop, d) for (iop, eop), d in zip(cams, dists)]
    pi, ci = np.tile(np.arange(n), 2), np.repeat([0, 1], n)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)

    def ours(obs):
        return intersect_batch(ours_cams, pi, ci, np.concatenate(obs))

    def with_cv2(obs, converged):
        und = [cv2.undistortPointsIter(o.reshape(-1, 1, 2), K, d, None, K, crit) if converged
               else cv2.undistortPoints(o.reshape(-1, 1, 2), K, d, None, K) for o, (K, d, _) in zip(obs, cv)]
        Xh = cv2.triangulatePoints(cv[0][2], cv[1][2], und[0].reshape(-1, 2).T, und[1].reshape(-1, 2).T)
        return (Xh[:3] / Xh[3]).T

    t_o, t_5, t_c = [], [], []
    for _ in range(repeat):
        t_o.append(_timed(ours, xy)[0])
        t_5.append(_timed(with_cv2, uv, False)[0])
        t_c.append(_timed(with_cv2, uv, True)[0])
    res = ours(xy)
    scale = np.abs(XYZ).max()
    e_o = np.abs(ours(xy_exact).XYZ - XYZ).max() / scale
    e_5 = np.abs(with_cv2(uv_exact, False) - XYZ).max() / scale
    e_c = np.abs(with_cv2(uv_exact, True) - XYZ).max() / scale
    print(f"intersection with distortion, 2 cameras x {n} points (0.5 px noise), best of {repeat}: ours "
          f"{n / min(t_o):.3g} points/s, cv2.undistortPointsIter (converged) + triangulatePoints "
          f"{n / min(t_c):.3g} points/s (speedup {min(t_c) / min(t_o):.2f}), cv2.undistortPoints (5 iterations) "
          f"+ triangulatePoints {n / min(t_5):.3g} points/s (speedup {min(t_5) / min(t_o):.2f}); exact data: "
          f"ours within {e_o:.1e} relative, cv2 converged {e_c:.1e}, cv2 5 iterations {e_5:.1e}")
    rows = [["intersection with distortion", _g(n / min(t_o)),
             f"{_g(n / min(t_c))} (`undistortPointsIter` converged + `triangulatePoints`)",
             f"{min(t_c) / min(t_o):.2f}"],
            ["", "", f"{_g(n / min(t_5))} (`undistortPoints`, 5 iterations, + `triangulatePoints`)",
             f"{min(t_5) / min(t_o):.2f}"]]
    return bool(e_o <= 1e-9 and res.converged.all()), rows


def _dlt_px(P, XYZ):
    h = XYZ @ P[:, :3].T + P[:, 3]
    return h[:, :2] / h[:, 2:]


def _timed(f, *args):
    t = time.perf_counter()
    r = f(*args)
    return time.perf_counter() - t, r


if __name__ == "__main__":
    raise SystemExit(main())
