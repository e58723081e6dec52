"""Scene files and ``dltlab check`` as a user runs them: validation and bad input."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from test_scene_file import BAD, _mutate

ROOT = Path(__file__).resolve().parents[2]
DLTLAB = str(Path(sys.executable).with_name("dltlab"))


def _check(*args, out):
    return subprocess.run([DLTLAB, "check", *map(str, args), "--out", str(out)], capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_check_bad_scene_one_line_exit_2_and_no_output(case, tmp_path):
    fn, words = BAD[case]
    f = tmp_path / "scene.json"
    f.write_text(json.dumps(_mutate(fn)))
    out = tmp_path / "out"
    p = _check("--scene", f, out=out)
    assert p.returncode == 2, (p.stdout[-500:], p.stderr[-500:])
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in p.stderr
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("text,words", [("{not json", "not valid JSON"), ('{"a": NaN}', "NaN is not a finite"),
                                        ("[]", "scene: [] is not of type 'object'")])
def test_check_unparseable_scene(tmp_path, text, words):
    f = tmp_path / "scene.json"
    f.write_text(text)
    p = _check("--scene", f, out=tmp_path / "out")
    assert p.returncode == 2 and words in p.stderr and "Traceback" not in p.stderr


def test_check_missing_scene_file(tmp_path):
    p = _check("--scene", tmp_path / "nope.json", out=tmp_path / "out")
    assert p.returncode == 2 and "cannot read scene" in p.stderr


@pytest.mark.blender
def test_check_that_fails_exits_1_with_a_complete_report(tmp_path):
    d = json.loads((ROOT / "tests" / "data" / "small-discs.json").read_text())
    d["tolerances"] = {"detection_rms_px": 0.0001}
    f = tmp_path / "tight.json"
    f.write_text(json.dumps(d))
    p = _check("--scene", f, "--json", out=tmp_path / "out")
    assert p.returncode == 1, p.stderr[-1000:]
    rep = json.loads(p.stdout)
    assert rep["pass"] is False and any("detection RMS" in x for x in rep["failures"])
    assert json.loads((tmp_path / "out" / "report.json").read_text())["pass"] is False
