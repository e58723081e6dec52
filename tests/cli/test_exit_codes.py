"""The command's contract as a user meets it: help with no arguments, --version, exit 3
and one line for a broken environment, and a passing skewed-camera check with nothing
but our own progress on stderr."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from dltlab import __version__

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"
DLTLAB = str(Path(sys.executable).with_name("dltlab"))


def run(*args, env=None, timeout=300):
    return subprocess.run([DLTLAB, *map(str, args)], capture_output=True, text=True, timeout=timeout, env=env)


def test_no_arguments_prints_the_commands():
    p = run()
    assert p.returncode == 0 and p.stderr == ""
    for cmd in ("tables", "forward", "estimate", "decompose", "check", "dataset"):
        assert cmd in p.stdout


def test_version():
    p = run("--version")
    assert p.returncode == 0 and p.stdout.strip() == f"dltlab {__version__}"


def test_negative_numbers_with_exponents_are_values():
    p = run("decompose", "0.0749973", "0.00413615", "-0.00371907", "-71.69530893", "-0.00366841", "0.06998742",
            "0.0038604", "-74.03981347", "-2.624e-05", "2.62e-05", "-4.9998e-04", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["dlt"][8] == -2.624e-05


def _shadow(tmp_path, module, text):
    """A folder that, first on PYTHONPATH, replaces ``module`` with one that fails to import."""
    d = tmp_path / "shadow"
    (d / module).mkdir(parents=True)
    (d / module / "__init__.py").write_text(text)
    return {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(d), "HOME": str(tmp_path)}


def test_missing_module_is_exit_3_with_one_line(tmp_path):
    env = _shadow(tmp_path, "bpy", "raise ModuleNotFoundError(\"No module named 'bpy'\", name='bpy')\n")
    p = run("check", "--scene", SMALL, "--noise-free", "--out", tmp_path / "out", env=env)
    assert p.returncode == 3, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "'bpy' is missing" in lines[-1] and "Traceback" not in p.stderr
    assert not (tmp_path / "out" / "report.json").exists()


@pytest.mark.blender
def test_missing_osl_tools_are_exit_3_with_one_line(tmp_path):
    d = json.loads(SMALL.read_text())
    d["camera"]["alpha_rad"] = 0.003
    f = tmp_path / "skew.json"
    f.write_text(json.dumps(d))
    env = _shadow(tmp_path, "oslquery", "raise ImportError('oslquery is broken here')\n")
    p = run("check", "--scene", f, "--noise-free", "--out", tmp_path / "out", env=env)
    assert p.returncode == 3, (p.stdout, p.stderr[-2000:])
    last = p.stderr.strip().splitlines()[-1]
    assert "OSL" in last and "bpy==5.0.1" in last and "Traceback" not in p.stderr


@pytest.mark.blender
def test_passing_skewed_check_prints_no_traceback(tmp_path):
    """The custom (OSL) camera: Cycles' own shader callback and its engine's destructor
    used to print two tracebacks on a passing run."""
    d = json.loads(SMALL.read_text())
    d["camera"]["alpha_rad"] = 0.003
    f = tmp_path / "skew.json"
    f.write_text(json.dumps(d))
    p = run("check", "--scene", f, "--out", tmp_path / "out", "--json")
    assert p.returncode == 0, p.stderr[-2000:]
    rep = json.loads(p.stdout)
    assert rep["pass"] and rep["camera_model"] == "custom"
    assert "Traceback" not in p.stderr and "Exception ignored" not in p.stderr, p.stderr
    ours = [ln for ln in p.stderr.splitlines() if not ln.startswith("[dltlab check]")]
    assert all("render" in ln and "Saved" in ln for ln in ours), ours   # Blender's one "Saved:" line


def test_the_command_starts_without_opencv_and_says_so_where_it_needs_it(tmp_path):
    env = _shadow(tmp_path, "cv2", "raise ModuleNotFoundError(\"No module named 'cv2'\", name='cv2')\n")
    assert run("--version", env=env).returncode == 0
    p = run("tables", env=env)
    assert p.returncode == 0 and "24 of 24 tables match" in p.stdout, p.stderr
    p = run("check", "--scene", SMALL, "--out", tmp_path / "out", env=env)
    assert p.returncode == 3 and "'cv2' is missing" in p.stderr and "Traceback" not in p.stderr


def test_a_closed_pipe_is_not_an_error(tmp_path):
    p = subprocess.run(["bash", "-c", f"'{DLTLAB}' tables 2>'{tmp_path}/err' | head -c 1 >/dev/null; "
                                      "echo ${PIPESTATUS[0]}"], capture_output=True, text=True, timeout=120)
    assert p.stdout.strip() == "0" and (tmp_path / "err").read_text() == ""


def test_negative_looking_file_names_reach_the_command_unchanged(tmp_path):
    p = run("estimate", "-1.5")
    assert p.returncode == 2 and "cannot read -1.5" in p.stderr and "' -1.5'" not in p.stderr


def test_json_before_verify_is_kept(tmp_path):
    p = run("dataset", "--json", "verify", tmp_path)
    assert p.returncode == 1 and json.loads(p.stdout)["ok"] is False
    p = run("dataset", "verify", tmp_path, "--json")
    assert p.returncode == 1 and json.loads(p.stdout)["ok"] is False


@pytest.mark.parametrize("args, words", [
    (["--samples", "0"], "--samples must be >= 1; got 0"),
    (["--adaptive-threshold", "2"], "--adaptive-threshold must be in [0, 1] (0: off); got 2.0"),
])
def test_render_overrides_out_of_range_are_exit_2_with_one_line(tmp_path, args, words):
    r = run("check", "--scene", SMALL, "--out", tmp_path / "out", *args)
    assert r.returncode == 2
    assert r.stderr.strip().endswith(words) and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_noise_free_check_reports_its_render_settings(tmp_path):
    r = run("check", "--scene", SMALL, "--out", tmp_path, "--noise-free", "--samples", "32",
            "--adaptive-threshold", "0.01", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["render"] == {"engine": "CYCLES", "samples": 32, "seed": 0,
                                              "adaptive_threshold": 0.01, "min_samples": 4}
    assert "adaptive sampling, 4-32 samples, threshold 0.01" in (tmp_path / "report.md").read_text()
