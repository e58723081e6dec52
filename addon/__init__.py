"""dltlab: the Blender extension, and the package that holds core and the command line.

Importing this package must not need Blender: scripts and tests use its pure parts
(core, the scene schema, detection, the report) from plain Python. Blender's own entry
points, register() and unregister(), import bpy only when Blender calls them.
"""

__version__ = "0.1.0"


def register():
    from . import blender_ui

    blender_ui.register()


def unregister():
    from . import blender_ui

    blender_ui.unregister()
