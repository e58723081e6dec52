"""Everything that drives Blender through the bpy module: camera placement and read-back
(``camera``), targets (``targets``), render settings and the render call (``render``),
a scene file into a Blender scene (``build``) and back (``scene_io``).

Importing this package needs no bpy; its modules do.
"""
