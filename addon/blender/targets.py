"""Targets in Blender (needs bpy): emissive discs and ArUco coded markers.

Each target's point (ground X, Y, Z) is the disc's centre or the marker's centre. A
target faces the camera's perspective centre ("camera") or a declared ground normal.
Materials are pure emission, so the render does not depend on lights: a disc is white on
the black world; a marker's texture (cv2.aruco, one white quiet-zone cell around it)
is shown as is, with 'Closest' interpolation so cell edges stay sharp.
"""

import bpy
import numpy as np

from .. import boards
from ..target_geometry import QUIET_CELLS, marker_extent, target_frames

COLLECTION = "dltlab targets"
DISC_SEGMENTS = 96    # a disc's polygon: its area differs from the circle's by 0.07 %
MARKER_CELL_PX = 16   # texture pixels per marker cell ('Closest' keeps the edges sharp)


def _collection(scene):
    col = bpy.data.collections.get(COLLECTION)
    if col is None:
        col = bpy.data.collections.new(COLLECTION)
    if col.name not in scene.collection.children:
        scene.collection.children.link(col)
    return col


def clear(scene):
    col = bpy.data.collections.get(COLLECTION)
    if col is None:
        return
    for obj in list(col.objects):
        data = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if data is not None and data.users == 0:
            bpy.data.meshes.remove(data)


def _emission_material(name, image=None):
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:  # Blender 5 materials come with a node tree; use_nodes is deprecated
        mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 1.0
    if image is None:
        em.inputs["Color"].default_value = (1, 1, 1, 1)
        mat.diffuse_color = (1, 1, 1, 1)  # Workbench shows this
    else:
        tex = nt.nodes.new("ShaderNodeTexImage")
        tex.image = image
        tex.interpolation = "Closest"
        tex.extension = "EXTEND"
        nt.links.new(tex.outputs["Color"], em.inputs["Color"])
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    return mat


def _disc_mesh(segments=DISC_SEGMENTS):
    mesh = bpy.data.meshes.new("dltlab disc")
    ang = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    verts = [(0.0, 0.0, 0.0)] + [(0.5 * np.cos(a), 0.5 * np.sin(a), 0.0) for a in ang]
    faces = [(0, 1 + i, 1 + (i + 1) % segments) for i in range(segments)]
    mesh.from_pydata(verts, [], faces)
    mesh.update()
    return mesh


def _square_mesh(name):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(-0.5, -0.5, 0), (0.5, -0.5, 0), (0.5, 0.5, 0), (-0.5, 0.5, 0)], [], [(0, 1, 2, 3)])
    uv = mesh.uv_layers.new(name="UVMap")
    for loop, co in zip(uv.data, [(0, 0), (1, 0), (1, 1), (0, 1)]):
        loop.uv = co
    mesh.update()
    return mesh


def marker_image_array(dictionary, marker_id, cell_px=MARKER_CELL_PX):
    """The marker as a float image (rows top to bottom), black square plus a white quiet zone."""
    import cv2

    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    cells = d.markerSize + 2
    img = cv2.aruco.generateImageMarker(d, int(marker_id), cells * cell_px, borderBits=1)
    img = np.pad(img, QUIET_CELLS * cell_px, constant_values=255)
    return img.astype(np.float32) / 255.0, cells


def _packed_image(name, arr, pack=True):
    """A grey float image (rows top to bottom) as a non-colour Blender image, packed into the
    .blend file where ``pack`` (the add-on's scenes are saved; a render from the command line
    is not, and packing 120 marker textures took half a second: the render is the same)."""
    h, w = arr.shape
    img = bpy.data.images.new(name, w, h, alpha=False, float_buffer=True)
    img.colorspace_settings.name = "Non-Color"
    rgba = np.ones((h, w, 4), np.float32)
    rgba[..., :3] = arr[::-1, :, None]  # Blender's pixel rows run bottom to top
    img.pixels.foreach_set(rgba.ravel())
    if pack:
        img.pack()
    return img


def _marker_image(dictionary, marker_id, pack=True):
    arr, cells = marker_image_array(dictionary, marker_id)
    return _packed_image(f"aruco {marker_id}", arr, pack), cells


def _board_object(b, dictionary, origin, k, pack=True):
    """A ChArUco board as a textured, emissive quad in its pose (``boards``)."""
    arr, margin = boards.board_image(b, dictionary, boards.RASTER_PX_PER_SQUARE)
    img = _packed_image(f"charuco {k}", arr, pack)
    x1, y1 = b["squares_x"] * b["square"] + margin, b["squares_y"] * b["square"] + margin
    corners = [(-margin, -margin), (x1, -margin), (x1, y1), (-margin, y1)]
    verts = boards.to_ground(b, corners) - origin
    mesh = bpy.data.meshes.new(f"charuco board {k}")
    mesh.from_pydata([tuple(v) for v in verts], [], [(0, 1, 2, 3)])
    uv = mesh.uv_layers.new(name="UVMap")
    for loop, (x, y) in zip(uv.data, corners):   # image row 0 is the board's top (y = -margin)
        loop.uv = ((x + margin) / (x1 + margin), 1.0 - (y + margin) / (y1 + margin))
    mesh.update()
    mesh.materials.append(_emission_material(f"charuco {k}", img))
    obj = bpy.data.objects.new(f"charuco board {k}", mesh)
    obj["dltlab_board"] = k
    return obj


def build(scene, sc, pack=True):
    """Create the scene's targets (local coordinates = ground - sc.origin), each in its
    frame (``target_geometry``). Returns objects. ``pack``: pack their textures into the
    .blend file (``_packed_image``)."""
    col = _collection(scene)
    clear(scene)
    objs = []
    if sc.target_kind == "charuco":
        for k, b in enumerate(sc.boards):
            obj = _board_object(b, sc.dictionary, sc.origin, k, pack)
            col.objects.link(obj)
            objs.append(obj)
        return objs
    if sc.target_kind == "disc":
        mesh, mat = _disc_mesh(), _emission_material("dltlab disc")
        mesh.materials.append(mat)
    for pid, P, R in zip(sc.ids, sc.points, target_frames(sc)):
        if sc.target_kind == "disc":
            obj = bpy.data.objects.new(f"target {pid}", mesh)
            scale = sc.target_size
        else:
            img, _ = _marker_image(sc.dictionary, pid, pack)
            m = _square_mesh(f"marker {pid}")
            m.materials.append(_emission_material(f"marker {pid}", img))
            obj = bpy.data.objects.new(f"target {pid}", m)
            scale = marker_extent(sc)
        M = np.eye(4)
        M[:3, :3] = R * scale
        M[:3, 3] = P - sc.origin
        obj.matrix_world = _matrix(M)
        obj["dltlab_id"] = int(pid)
        col.objects.link(obj)
        objs.append(obj)
    return objs


def _matrix(M):
    import mathutils

    return mathutils.Matrix(M.tolist())
