import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_pp_offset_monte_carlo_writes_png(tmp_path):
    out = tmp_path / "pp.png"
    p = subprocess.run([sys.executable, ROOT / "scripts" / "pp_offset_monte_carlo.py", "--out", out,
                        "--trials", "10", "--max-offset-mm", "20"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*"))
    assert "DLT rounding" in p.stdout


def test_pp_offset_monte_carlo_bad_input(tmp_path):
    p = subprocess.run([sys.executable, ROOT / "scripts" / "pp_offset_monte_carlo.py", "--out",
                        tmp_path / "x.png", "--trials", "2"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "Traceback" not in p.stderr


def test_make_scenes_regenerates_the_shipped_scene_files(tmp_path):
    """The shipped fields come from ``dltlab.fields`` (the layout generator): regenerated,
    they are the shipped files byte for byte."""
    p = subprocess.run([sys.executable, ROOT / "scripts" / "make_scenes.py", "--out", tmp_path],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    shipped = sorted((ROOT / "scenes").glob("*.json"))
    assert [f.name for f in shipped] == sorted(f.name for f in tmp_path.glob("*.json"))
    for f in shipped:
        assert (tmp_path / f.name).read_bytes() == f.read_bytes(), f.name


def test_pp_offset_monte_carlo_wants_a_png(tmp_path):
    p = subprocess.run([sys.executable, ROOT / "scripts" / "pp_offset_monte_carlo.py", "--out", tmp_path / "plot"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and ".png" in p.stderr and "Traceback" not in p.stderr
