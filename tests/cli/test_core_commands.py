"""The dltlab command as a user runs it: the installed console script, in a subprocess."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dltlab.core import ground_to_image
from dltlab.core.slides import experiments

DLTLAB = str(Path(sys.executable).with_name("dltlab"))


def run(*args, check_rc=None):
    p = subprocess.run([DLTLAB, *map(str, args)], capture_output=True, text=True, timeout=120)
    if check_rc is not None:
        assert p.returncode == check_rc, (p.returncode, p.stdout[-2000:], p.stderr[-2000:])
    return p


def assert_bad_input(p, *words):
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    for w in words:
        assert w in lines[0], lines[0]


def seed_csv(tmp_path, exp="exp1", noise=0.0, extra=()):
    iop, eop = experiments.seed_camera(exp)
    X = experiments.seed_points()
    xy = ground_to_image(X, iop, eop) + np.random.default_rng(0).normal(0, noise, (len(X), 2))
    f = tmp_path / "control.csv"
    lines = ["id,X,Y,Z,x,y"] + [f"{i + 1},{a},{b},{c},{u!r},{v!r}" for i, ((a, b, c), (u, v)) in enumerate(zip(X, xy))]
    f.write_text("\n".join(list(lines) + list(extra)) + "\n")
    return f


def test_tables_json_passes_and_shows_raw_and_corrected_factorization2():
    p = run("tables", "--json", check_rc=0)
    out = json.loads(p.stdout)
    assert out["pass"] is True
    names = {t["table"] for t in out["tables"]}
    assert {"R_factorization2", "R_factorization2_corrected", "K_rq", "perspective_centre"} <= names
    assert all(t["match"] for t in out["tables"])
    assert set(out["analysis"]) == {"exp1", "exp2"}


def test_tables_text_reports_every_match():
    p = run("tables", check_rc=0)
    assert "24 of 24 tables match (16 printed)" in p.stdout
    assert "MISMATCH" not in p.stdout


def test_forward_with_points(tmp_path):
    pts = tmp_path / "pts.csv"
    pts.write_text("id,X,Y,Z\n1,-200,-200,100\n2,1000,1000,3000\n")
    p = run("forward", "--iop", 0, 0, 150, 140, 0, "--eop", 1000, 1000, 2000, 3, 3, 3,
            "--points", pts, "--json", check_rc=0)
    out = json.loads(p.stdout)
    np.testing.assert_allclose(out["dlt"][:4], [0.07499730, 0.00413615, -0.00371907, -71.69530893], atol=5e-9)
    assert out["points"][0]["behind_camera"] is False and out["points"][1]["behind_camera"] is True
    assert out["points"][1]["x"] is None


def test_estimate_json_shape(tmp_path):
    p = run("estimate", seed_csv(tmp_path, noise=0.001), "--json", check_rc=0)
    out = json.loads(p.stdout)
    assert len(out["dlt"]) == 11
    assert set(out["methods"]) == {"closed_form", "factorization", "rq"}
    for m in out["methods"].values():
        assert set(m["iop"]) == {"xp", "yp", "cx", "cy", "alpha"}
        assert set(m["eop"]) == {"X0", "Y0", "Z0", "omega_deg", "phi_deg", "kappa_deg"}
        assert np.array(m["K"]).shape == (3, 3) and np.linalg.det(m["R"]) == pytest.approx(1)
    ref = out["refined"]
    assert set(ref["std"]) == set(ref["iop"]) | set(ref["eop"])
    assert ref["sigma0"] > 0
    # 1 um of image noise: every parameter within 4 predicted sigmas of the seed's camera,
    # and the sigmas small (the seed's geometry gives about 0.09 mm for cx at 1 um)
    truth = {"cx": 150.0, "cy": 140.0, "xp": 0.0, "yp": 0.0, "X0": 1000.0, "Y0": 1000.0, "Z0": 2000.0,
             "omega_deg": 3.0, "phi_deg": 3.0, "kappa_deg": 3.0}
    values = {**ref["iop"], **ref["eop"]}
    for k, t in truth.items():
        assert abs(values[k] - t) <= 4 * ref["std"][k], (k, values[k], ref["std"][k])
    assert ref["std"]["cx"] < 0.2 and ref["std"]["omega_deg"] < 0.01


def test_estimate_text_runs(tmp_path):
    p = run("estimate", seed_csv(tmp_path), check_rc=0)
    assert "Refined by the collinearity equations" in p.stdout


def test_decompose_json_is_the_seed_exp1():
    L = experiments.printed_dlt("exp1")
    out = json.loads(run("decompose", *L, "--json", check_rc=0).stdout)
    for m in out["methods"].values():
        assert m["eop"]["X0"] == pytest.approx(999.99998323, abs=5e-9)
        assert m["iop"]["cx"] == pytest.approx(150.00062621, abs=5e-9)
    assert out["methods"]["factorization"]["det_R_raw"] == pytest.approx(-1)


@pytest.mark.parametrize("content,words", [
    ("", ["empty"]),
    ("id,X,Y,Z,u,v\n", ["header"]),
    ("id,X,Y,Z,x,y\n1,0,0,0,0,0\n2,1,0,0,1,0\n3,0,1,0,0,1\n", ["at least 6"]),
    ("id,X,Y,Z,x,y\n" + "".join(f"{i},{i % 3},{i // 3},0,{i},{i * 2}\n" for i in range(9)), ["coplanar"]),
    ("id,X,Y,Z,x,y\n1,0,0,0,nan,0\n", ["line 2", "x is nan"]),
    ("id,X,Y,Z,x,y\n1,0,0,zero,0,0\n", ["line 2", "not a number"]),
    ("id,X,Y,Z,x,y\n1,0,0,0,0\n", ["line 2", "5 fields"]),
])
def test_estimate_bad_input_one_line_exit_2(tmp_path, content, words):
    f = tmp_path / "bad.csv"
    f.write_text(content)
    assert_bad_input(run("estimate", f), *words)


def test_estimate_duplicate_ids_and_missing_file(tmp_path):
    f = seed_csv(tmp_path, extra=["3,0,0,0,0,0"])
    assert_bad_input(run("estimate", f), "duplicate point id")
    assert_bad_input(run("estimate", tmp_path / "nope.csv"), "cannot read")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00\x01")
    assert_bad_input(run("estimate", tmp_path / "bin.csv"), "not a text CSV")


def test_decompose_and_forward_bad_input():
    assert_bad_input(run("decompose", *([0] * 11)), "singular")
    assert_bad_input(run("decompose", 1, 2, 3), "error")
    assert_bad_input(run("decompose", *(["nan"] * 11)), "NaN")
    assert_bad_input(run("forward", "--iop", 0, 0, -150, 140, 0, "--eop", 0, 0, 0, 0, 0, 0), "principal distances")
