"""Run in a fresh Python with BLENDER_USER_RESOURCES set: install the built extension
zip into the user repository, enable it, and drive its operators. Prints one JSON line."""

import json
import sys
import tempfile
from pathlib import Path

import bpy

zip_path, scene_file = sys.argv[1], sys.argv[2]
bpy.ops.wm.read_factory_settings(use_empty=True)
result = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
import addon_utils  # noqa: E402

enabled = [m.__name__ for m in addon_utils.modules() if addon_utils.check(m.__name__)[1]]
module = sys.modules.get("bl_ext.user_default.dltlab")
out = Path(tempfile.mkdtemp())
info = {"install": sorted(result), "enabled": "bl_ext.user_default.dltlab" in enabled,
        "module_file": getattr(module, "__file__", None), "has_props": hasattr(bpy.types.Scene, "dltlab")}
info["load"] = sorted(bpy.ops.dltlab.load_scene(filepath=scene_file))
info["save"] = sorted(bpy.ops.dltlab.save_scene(filepath=str(out / "saved.json")))
info["round_trip"] = json.loads(Path(scene_file).read_text()) == json.loads((out / "saved.json").read_text())
bpy.context.scene.dltlab.output_dir = str(out / "report")
info["check"] = sorted(bpy.ops.dltlab.check())
rep = json.loads(bpy.context.scene.dltlab.report_json)
info["pass"] = rep["pass"]
info["report_written"] = (out / "report" / "report.json").exists()
core_mod = sys.modules.get("bl_ext.user_default.dltlab.core")
info["core_file"] = getattr(core_mod, "__file__", None)
print("RESULT " + json.dumps(info))
