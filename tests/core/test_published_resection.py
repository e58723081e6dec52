"""Published worked examples of space resection, reproduced to the digits their sources print.

Data and full citations: tests/data/published/resection_*.json (each has a ``source``).

1. Mikhail, Bethel & McGlone, "Introduction to Modern Photogrammetry" (Wiley 2001), sample
   data as typed in jeffwalton/photogrammetry-resection (resect.inp, cam.inp at commit
   1d207a7d), solution printed by its notebook single_photo_resection.ipynb at commit
   2bbf19bf (scipy leastsq with analytic Jacobian; 16-17 significant digits printed).
   The printed digits are those of a converged least-squares solution, so we hold ours to
   the minimum's own resolution: each parameter within 1e-6 of its standard deviation
   (1.6e-10 rad, 1.4e-7 ground units), the sum of squares to 1e-10. (The solution's last
   digits follow the floating-point rounding of the machine's BLAS kernels: on one CPU ours
   agreed to 1e-11 rad, on another (AMD EPYC, OpenBLAS DYNAMIC_ARCH) to 2.2e-11 rad and
   1.8e-8 ground units, with a sum of squares 5e-13 below the printed one.)
2. Zhang, Pan & Wang, "Photogrammetry" (摄影测量学), 2nd ed., Wuhan University Press: the
   space resection example (f = 153.24 mm, 4 points), solution printed in
   yuwei0922/AP-Project data/SpaceResection_Result.txt at commit f34e20cc: Xs, Ys, Zs to
   2 decimals, phi, omega, kappa (the phi-omega-kappa system) to 5 decimals, the RMS error
   to 8 decimals in metres. We round ours the same way and compare the strings.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from dltlab.core import Iop
from dltlab.core.resection import resect

DATA = Path(__file__).resolve().parents[1] / "data" / "published"


def load(name):
    d = json.loads((DATA / name).read_text())
    pts = d["points"]
    XYZ = np.array([[p["X"], p["Y"], p["Z"]] for p in pts])
    xy = np.array([[p["x"], p["y"]] for p in pts])
    iop = Iop.simple(d["iop"]["xp"], d["iop"]["yp"], d["iop"]["c"])
    return d, XYZ, xy, iop, [p["id"] for p in pts]


def test_sources_are_cited():
    for f in sorted(DATA.glob("resection_*.json")):
        d = json.loads(f.read_text())
        assert "commit" in d["source"] and len(d["points"]) >= 4, f.name


def test_mikhail_bethel_mcglone_sample_to_the_printed_digits():
    d, XYZ, xy, iop, ids = load("resection_mikhail_bethel_mcglone.json")
    r = resect(XYZ, xy, iop, ids=ids)
    p = d["printed"]
    e = r.eop
    # M = M_kappa M_phi M_omega of the source is R^T here: the same three angles.
    for name in ("omega_rad", "phi_rad", "kappa_rad", "X0", "Y0", "Z0"):
        assert getattr(e, name) == pytest.approx(p[name], abs=1e-6 * r.std[name]), name
    ssr = float((r.residuals ** 2).sum())
    assert ssr == pytest.approx(p["sum_squared_residuals_mm2"], rel=1e-10)
    assert r.sigma0 == pytest.approx(np.sqrt(ssr / (2 * 5 - 6)), rel=1e-12)
    assert r.start in ("p3p", "dlt") and not r.warnings


def phi_omega_kappa(R):
    """The phi-omega-kappa angles (R = R_Y(phi) R_X(omega) R_Z(kappa)) of an image-to-ground
    R, by the source's element formulas (a3 = -sin phi cos omega, b3 = -sin omega, ...)."""
    omega = np.arcsin(-R[1, 2])
    phi = np.arctan2(-R[0, 2], R[2, 2])
    kappa = np.arctan2(R[1, 0], R[1, 1])
    return phi, omega, kappa


def test_wuhan_textbook_example_to_the_printed_digits():
    d, XYZ, xy, iop, ids = load("resection_wuhan_textbook.json")
    r = resect(XYZ, xy, iop, ids=ids)
    p = d["printed"]
    assert f"{r.eop.X0:.2f}" == p["Xs"]
    assert f"{r.eop.Y0:.2f}" == p["Ys"]
    assert f"{r.eop.Z0:.2f}" == p["Zs"]
    R = r.eop.R_image_to_ground
    phi, omega, kappa = phi_omega_kappa(R)
    assert f"{phi:.5f}" == p["phi_rad"]
    assert f"{omega:.5f}" == p["omega_rad"]
    assert f"{kappa:.5f}" == p["kappa_rad"]
    # The source's R_Y R_X R_Z rebuilt from its angles is ours, and its printed matrix
    # (formed one iteration before convergence) agrees to its 5 printed decimals.
    cp, sp, cw, sw, ck, sk = np.cos(phi), np.sin(phi), np.cos(omega), np.sin(omega), np.cos(kappa), np.sin(kappa)
    R_src = (np.array([[cp, 0, -sp], [0, 1, 0], [sp, 0, cp]]) @ np.array([[1, 0, 0], [0, cw, -sw], [0, sw, cw]])
             @ np.array([[ck, -sk, 0], [sk, ck, 0], [0, 0, 1]]))
    np.testing.assert_allclose(R_src, R, atol=1e-14)
    np.testing.assert_array_equal(np.round(R, 5), np.round(np.array(p["R_image_to_ground"]), 5))
    # RMS error of unit weight, printed in metres (the source computes in m).
    assert f"{r.sigma0 / 1000:.8f}" == p["rms_error_m"]
