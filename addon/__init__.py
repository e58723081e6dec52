"""dltlab: the package that holds core, the Blender loop and the command line.

Importing this package must not need Blender: scripts and tests use its pure parts
(core, the scene schema, detection, the report) from plain Python. The modules named
``blender_*`` and ``pipeline.run_check`` import bpy when they run. The add-on's panel,
operators and register()/unregister() are not written yet (issue 4).
"""

__version__ = "0.1.0"
