"""dltlab: the package that holds core, the Blender loop and the command line.

Importing this package must not need Blender: scripts and tests use its pure parts
(core, the scene schema, detection, the report) from plain Python. The modules named
``blender_*`` and ``pipeline.run_check`` import bpy when they run, and so do Blender's
entry points register()/unregister() (``blender_ui``).
"""

__version__ = "0.1.0"


def register():
    from . import blender_ui

    blender_ui.register()


def unregister():
    from . import blender_ui

    blender_ui.unregister()
