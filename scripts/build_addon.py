"""Build the Blender extension zip: dist/dltlab-<version>.zip (or with a platform suffix).

Stages build/extension/dltlab/ from addon/ (the extension's source), vendors core/ as its
sub-package ``core`` (so ``from .core import ...`` reads the same as in the source tree),
downloads the wheels pinned in addon/wheels.txt for the manifest's platforms, then runs
Blender's own extension tool (bpy's ``blender_ext.py``): ``validate`` and ``build``.

    python scripts/build_addon.py [--out dist]
"""

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def blender_ext():
    import bpy  # noqa: F401 - only to find the wheel's files

    local = Path(bpy.utils.resource_path("LOCAL"))
    tool = local / "scripts" / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    if not tool.exists():
        raise SystemExit(f"build_addon: Blender's extension tool is not at {tool}")
    return tool


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "dist"))
    a = ap.parse_args(argv)
    stage = ROOT / "build" / "extension" / "dltlab"
    if stage.exists():
        shutil.rmtree(stage)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "addon", stage, ignore=ignore)
    shutil.copytree(ROOT / "core", stage / "core", ignore=ignore)
    wheels = stage / "wheels"
    wheels.mkdir()
    reqs = [ln.strip() for ln in (ROOT / "addon" / "wheels.txt").read_text().splitlines()
            if ln.strip() and not ln.startswith("#")]
    subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--only-binary=:all:",
                    "--platform", "manylinux2014_x86_64", "--platform", "manylinux_2_17_x86_64",
                    "--python-version", "3.11", "--implementation", "cp", "-d", str(wheels), *reqs], check=True)
    tool = blender_ext()
    subprocess.run([sys.executable, str(tool), "validate", str(stage)], check=True)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, str(tool), "build", "--source-dir", str(stage), "--output-dir", str(out)],
                   check=True)
    zips = sorted(out.glob("dltlab-*.zip"))
    print(f"built {', '.join(str(z) for z in zips)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
