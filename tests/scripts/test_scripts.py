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
    assert not list(tmp_path.glob("*.part.png"))
    assert "DLT rounding" in p.stdout


def test_pp_offset_monte_carlo_bad_input(tmp_path):
    p = subprocess.run([sys.executable, ROOT / "scripts" / "pp_offset_monte_carlo.py", "--out",
                        tmp_path / "x.png", "--trials", "2"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "Traceback" not in p.stderr
