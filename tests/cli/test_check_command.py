"""Scene files and ``dltlab check`` as a user runs them: validation and bad input."""

import copy
import json
import subprocess
import sys
from pathlib import Path

import pytest

from dltlab import scene_file as scene_mod
from dltlab.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
DLTLAB = str(Path(sys.executable).with_name("dltlab"))
SEED = json.loads((ROOT / "scenes" / "seed-exp1.json").read_text())


def test_builtin_default_scene_is_the_shipped_seed_exp1_file():
    assert scene_mod.seed_scene_dict("exp1") == SEED
    assert scene_mod.seed_scene_dict("exp2") == json.loads((ROOT / "scenes" / "seed-exp2.json").read_text())


@pytest.mark.parametrize("path", sorted((ROOT / "scenes").glob("*.json")), ids=lambda p: p.name)
def test_shipped_scenes_validate(path):
    sc = scene_mod.load(path)
    assert len(sc.points) >= 6


def test_shipped_scenes_cover_the_issue():
    scenes = {p.stem: scene_mod.load(p) for p in (ROOT / "scenes").glob("*.json")}
    field = scenes["closerange-aruco"]
    assert field.target_kind == "aruco" and len(field.points) >= 100
    assert len(set(field.points[:, 2])) >= 3 and (field.width_px, field.height_px) == (1920, 1280)
    skew = scenes["skew-camera"]
    assert skew.iop.alpha != 0 and skew.iop.cx != skew.iop.cy and skew.blender_camera == "custom"


def _mutate(fn):
    d = copy.deepcopy(SEED)
    fn(d)
    return d


BAD = {
    "missing key": (lambda d: d["camera"].pop("cx_mm"), "camera: 'cx_mm' is a required property"),
    "misspelt key": (lambda d: d["camera"].update(cx_m=1.0), "camera: Additional properties"),
    "wrong type": (lambda d: d["camera"].update(width_px="2600"), "camera.width_px"),
    "focal <= 0": (lambda d: d["camera"].update(cx_mm=0.0), "camera.cx_mm"),
    "resolution 0": (lambda d: d["camera"].update(height_px=0), "camera.height_px"),
    "fewer than 6 targets": (lambda d: d["targets"].update(points=d["targets"]["points"][:5]), "targets.points"),
    "coplanar targets": (lambda d: [p.update(Z=100.0) for p in d["targets"]["points"]], "coplanar"),
    "sees no target": (lambda d: d["camera"].update(omega_deg=180.0), "sees none"),
    "unknown engine": (lambda d: d["render"].update(engine="LUXCORE"), "render.engine"),
    "duplicate ids": (lambda d: d["targets"]["points"][1].update(id=1), "duplicate id"),
    "negative samples": (lambda d: d["render"].update(samples=-3), "render.samples"),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_validate_names_the_problem(case):
    fn, words = BAD[case]
    with pytest.raises(InputError, match=None) as exc:
        scene_mod.validate(_mutate(fn), "s.json")
    assert words in str(exc.value) and "\n" not in str(exc.value)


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
