"""ChArUco boards end to end: the shipped two-board scene through `dltlab check`, a single
board refused by the check with the reason, and rendered by `dltlab dataset`."""

import copy
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]
PAIR = ROOT / "scenes" / "charuco-pair.json"
DLTLAB = str(Path(sys.executable).with_name("dltlab"))


def run(*args):
    return subprocess.run([DLTLAB, *map(str, args)], capture_output=True, text=True, timeout=600)


def test_two_boards_pass_the_check(tmp_path):
    p = run("check", "--scene", PAIR, "--out", tmp_path, "--json")
    assert p.returncode == 0, p.stderr[-2000:]
    rep = json.loads(p.stdout)
    assert rep["pass"] and rep["targets"]["detected"] >= 66          # 70 corners, a few may be refused
    assert rep["detection_rms_px"] < 0.03                              # measured 0.021 (benchmarks/charuco_accuracy.py)
    assert "Traceback" not in p.stderr


def _single(tmp_path):
    d = json.loads(PAIR.read_text())
    one = copy.deepcopy(d)
    one["name"] = "charuco-single"
    b = one["targets"].pop("boards")[0]
    one["targets"].update(b)
    f = tmp_path / "single.json"
    f.write_text(json.dumps(one))
    return f


def test_a_single_board_is_refused_by_the_check_with_what_it_could_give(tmp_path):
    p = run("check", "--scene", _single(tmp_path), "--out", tmp_path / "out")
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "one plane" in lines[0] and "homography" in lines[0] and "resection" in lines[0]
    assert not (tmp_path / "out").exists()


def test_a_single_board_makes_a_dataset(tmp_path):
    p = run("dataset", "--scene", _single(tmp_path), "--views", 2, "--out", tmp_path / "ds", "--angle-deg", 3,
            "--box", 0.05)
    assert p.returncode == 0, p.stderr[-2000:]
    det = json.loads((tmp_path / "ds" / "views" / "000000.det.json").read_text())
    assert len(det["detections"]) >= 30
    assert run("dataset", "verify", tmp_path / "ds").returncode == 0
