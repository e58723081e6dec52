"""Batched DLT estimate + decomposition against cv2.decomposeProjectionMatrix.

Generates M random cameras (IOP with skew, EOP anywhere) with 12 exact image points each,
then times, in one run:
  ours  estimate_dlt_batch (normalized L12 = 1 estimate) + decompose(closed form), all M;
  cv2   cv2.decomposeProjectionMatrix on each camera's true P, one call per camera in a
        Python loop (decomposition alone, no estimation).
It prints both times, the maximum relative differences of K, R and the perspective
centre, and as its last line speedup_vs_cv2=<cv2 time per camera / ours per camera>.

    python benchmarks/core_throughput.py [--cameras 100000] [--repeat 7]
"""

import argparse
import os
import time

import cv2
import numpy as np

from dltlab.core import calibration_matrix, decompose, estimate_dlt_batch, rotation_from_opk
from dltlab.core.dlt import dlt_from_kr, dlt_matrix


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
    print(f"speedup_vs_cv2={t_cv / t_ours:.2f}")
    return 0 if ok else 1


def _timed(f, *args):
    t = time.perf_counter()
    r = f(*args)
    return time.perf_counter() - t, r


if __name__ == "__main__":
    raise SystemExit(main())
