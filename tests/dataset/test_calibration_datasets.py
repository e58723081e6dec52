"""``dltlab dataset --poses calibration``: the coverage written when complete, checked by
``verify``, kept by ``--resume`` and shards; bad planner options one line, exit 2, nothing
written."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

from dltlab.dataset import calibration_poses, coverage
from dltlab.dataset.manifest import sha256

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"
DLTLAB = str(Path(sys.executable).with_name("dltlab"))
ARGS = ("--scene", SMALL, "--views", 4, "--poses", "calibration", "--cells", "4x3", "--seed", 2)


def run(*args):
    return subprocess.run([DLTLAB, "dataset", *map(str, args)], capture_output=True, text=True, timeout=600)


def truths(folder, n):
    return [json.loads((Path(folder) / "views" / f"{v:06d}.json").read_text()) for v in range(n)]


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    out = tmp_path_factory.mktemp("cal") / "ds"
    p = run(*ARGS, "--out", out)
    assert p.returncode == 0, p.stderr[-2000:]
    return out


def test_coverage_is_written_from_the_views_and_verified(planned):
    cfg = json.loads((planned / "dataset.json").read_text())
    assert cfg["poses"] == "calibration" and cfg["pose_options"] == {"max_tilt_deg": 45.0} and cfg["cells"] == [4, 3]
    ts = truths(planned, 4)
    assert cfg["coverage"] == coverage.of_views(ts, (4, 3))
    assert cfg["coverage"]["share"] == 1.0       # the planner covered every cell of a 3-D field
    m = json.loads((planned / "manifest.json").read_text())
    assert m["settings"]["coverage"] == cfg["coverage"] and "coverage.png" in m["files"]
    assert cv2.imread(str(planned / "coverage.png")) is not None
    # the views are the planner's poses, through Blender's camera read back
    from dltlab import scene_file
    sc = scene_file.load(SMALL)
    for t, e in zip(ts, calibration_poses.plan(sc, 4, 2, (4, 3))):
        assert abs(t["eop"]["X0"] - e.X0) < 1e-4 and abs(t["eop"]["Z0"] - e.Z0) < 1e-4
    p = run("verify", planned)
    assert p.returncode == 0 and "OK" in p.stdout


def _rewrite(folder, cfg):
    """dataset.json replaced, its checksum in the manifest too (so only the coverage check can object)."""
    (folder / "dataset.json").write_text(json.dumps(cfg))
    m = json.loads((folder / "manifest.json").read_text())
    m["files"]["dataset.json"] = sha256(folder / "dataset.json")
    (folder / "manifest.json").write_text(json.dumps(m))


def test_verify_reports_a_coverage_the_views_do_not_give(planned, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(planned, bad)
    cfg = json.loads((bad / "dataset.json").read_text())
    cfg["coverage"]["min_per_cell"] += 1
    cfg["coverage"]["share"] = 0.5
    _rewrite(bad, cfg)
    p = run("verify", bad)
    assert p.returncode == 1
    assert "coverage min_per_cell is" in p.stdout and "coverage share is 0.5; the views' truth gives 1.0" in p.stdout
    # an unreadable coverage is a problem, not a traceback
    cfg["coverage"]["cells"] = [0, 3]
    _rewrite(bad, cfg)
    p = run("verify", bad)
    assert p.returncode == 1 and "coverage is unreadable" in p.stdout and "Traceback" not in p.stderr
    # a dataset from before the coverage existed has none, and verifies
    del cfg["coverage"]
    _rewrite(bad, cfg)
    assert run("verify", bad).returncode == 0


def test_resume_and_shards_of_a_calibration_dataset(planned, tmp_path):
    out = tmp_path / "sharded"
    for shard in ("1/2", "0/2"):
        p = run(*ARGS, "--out", out, "--shard", shard)
        assert p.returncode == 0, p.stderr[-2000:]
    assert truths(out, 4) == truths(planned, 4)
    assert (out / "dataset.json").read_bytes() == (planned / "dataset.json").read_bytes()
    # a complete dataset resumed: nothing rendered, the same files
    p = run(*ARGS, "--out", out, "--resume")
    assert p.returncode == 0 and "0 rendered now" in p.stdout
    assert run("verify", out).returncode == 0


# each option's every bad value is in test_calibration_poses.py; here the command's answer to one of each
@pytest.mark.parametrize("args,words", [
    (["--views", 3, "--poses", "calibration", "--max-tilt-deg", 90], "--max-tilt-deg must be at least 0 and below 90"),
    (["--views", 3, "--cells", "0x6"], "--cells must be NXxNY with two positive integers"),
    (["--views", 8000, "--poses", "calibration"], "calibration views under these limits"),
    (["--views", 3, "--seed", -1], "--seed must be an integer >= 0"),
])
def test_bad_planner_options_one_line_exit_2_nothing_written(tmp_path, args, words):
    p = run("--scene", SMALL, "--out", tmp_path / "o", *args)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()
