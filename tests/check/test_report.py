"""The report's comparison and pass rule (pure)."""

import math

import numpy as np
import pytest

from dltlab import vocabulary
from dltlab.check import report
from dltlab.core import Eop, Iop


def _values(**over):
    v = {k: 0.0 for k in vocabulary.PARAMS}
    v.update(over)
    return v


def test_compare_error_sigma_and_pass_per_parameter():
    truth = vocabulary.camera_values(Iop(0.1, -0.2, 50.0, 50.5, 0.001), Eop.from_degrees(1, 2, 3, 4, 5, 6))
    recovered = dict(truth, cx_mm=truth["cx_mm"] + 0.03, X0=truth["X0"] - 0.5)
    sigma = _values(**{k: 0.01 for k in vocabulary.PARAMS})
    rows = report.compare(truth, truth, recovered, sigma, sigma_factor=4.0)
    assert list(rows) == list(vocabulary.PARAMS)
    assert rows["cx_mm"]["error"] == pytest.approx(0.03) and rows["cx_mm"]["pass"]        # 3 sigma
    assert rows["cx_mm"]["error_over_sigma"] == pytest.approx(3.0)
    assert rows["X0"]["error"] == pytest.approx(-0.5) and not rows["X0"]["pass"]          # 50 sigma
    assert all(rows[k]["pass"] and rows[k]["error"] == 0 for k in vocabulary.PARAMS if k not in ("cx_mm", "X0"))


def test_angle_errors_wrap_across_180_degrees():
    truth = _values(kappa_deg=179.9, omega_deg=-179.95)
    recovered = _values(kappa_deg=-179.9, omega_deg=179.95)
    rows = report.compare(truth, truth, recovered, _values(kappa_deg=0.1, omega_deg=0.1), 4.0)
    assert rows["kappa_deg"]["error"] == pytest.approx(0.2, abs=1e-9)
    assert rows["omega_deg"]["error"] == pytest.approx(-0.1, abs=1e-9)
    assert rows["kappa_deg"]["pass"] and rows["omega_deg"]["pass"]


def test_zero_sigma_passes_only_an_exact_value():
    rows = report.compare(_values(), _values(), _values(xp_mm=1e-12), _values(), 4.0)
    assert not rows["xp_mm"]["pass"] and rows["xp_mm"]["error_over_sigma"] == math.inf
    assert rows["yp_mm"]["pass"] and rows["yp_mm"]["error_over_sigma"] == 0.0


class _Scene:
    sigma_factor, detection_rms_px = 4.0, 0.05


def test_failures_name_each_broken_rule():
    rows = report.compare(_values(), _values(), _values(Z0=1.0), _values(Z0=0.1), 4.0)
    a = {"parameters": rows, "detection_rms_px": 0.08}
    fails = report.failures(_Scene(), a, noise_free=False)
    assert len(fails) == 2 and fails[0].startswith("Z0: |error| 1 > 4.0 x sigma 0.1")
    assert fails[1] == "detection RMS 0.0800 px > 0.05 px"
    assert report.failures(_Scene(), a, noise_free=True) == fails[:1]   # no detections, no RMS rule


def test_vocabulary_round_trip_and_units():
    iop, eop = Iop(0.1, -0.2, 50.0, 50.5, 0.001), Eop.from_degrees(10.0, 20.0, 30.0, 4.0, -5.0, 170.0)
    v = vocabulary.camera_values(iop, eop)
    assert list(v) == list(vocabulary.PARAMS) and v["kappa_deg"] == pytest.approx(170.0)
    assert vocabulary.iop_from_values(v) == iop
    np.testing.assert_allclose(vocabulary.eop_from_values(v).as_array(), eop.as_array(), rtol=1e-15)
    std = {"xp": 1, "yp": 2, "cx": 3, "cy": 4, "alpha": 5, "X0": 6, "Y0": 7, "Z0": 8,
           "omega_rad": math.radians(1), "phi_rad": math.radians(2), "kappa_rad": math.radians(3)}
    s = vocabulary.std_values(std)
    assert list(s) == list(vocabulary.PARAMS)
    assert (s["alpha_rad"], s["phi_deg"]) == (5, pytest.approx(2.0))
