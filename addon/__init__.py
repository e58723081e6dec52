"""dltlab: the package that holds core, the Blender loop, the dataset generator and the
command line.

Importing this package needs no Blender: scripts and tests use its pure parts (core, the
scene file, detection, the check's report) from plain Python. ``blender``, ``ui`` and the
check's Blender stages import bpy when they run, and so do Blender's entry points
register()/unregister().
"""

__version__ = "0.1.0"


def register():
    from . import ui

    ui.register()


def unregister():
    from . import ui

    ui.unregister()
