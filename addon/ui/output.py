"""Where the add-on's check writes its report: the folder policy, in one place (needs bpy)."""

import tempfile
from pathlib import Path

import bpy


def output_folder(scene):
    """Where the check writes: the chosen folder, else beside the .blend, else the
    extension's user folder (the only place an extension may write by itself)."""
    s = scene.dltlab
    if s.output_dir:
        return Path(bpy.path.abspath(s.output_dir))
    if bpy.data.filepath:
        return Path(bpy.data.filepath).parent / f"{Path(bpy.data.filepath).stem}_dltlab"
    try:
        return Path(bpy.utils.extension_path_user(__package__.rpartition('.')[0], path="reports", create=True))
    except ValueError:  # not installed as an extension (run from the source tree)
        return Path(tempfile.gettempdir()) / "dltlab-reports"
