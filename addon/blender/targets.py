"""Targets in Blender (needs bpy): discs, ArUco coded markers and ChArUco boards,
emissive (the default) or printed.

Each target's point (ground X, Y, Z) is the disc's centre or the marker's centre. A
target faces the camera's perspective centre ("camera") or a declared ground normal.

Emissive: materials are pure emission, so the render does not depend on lights: a disc
is white on the black world; a marker's texture (cv2.aruco, one white quiet-zone cell
around it) is shown as is, with 'Closest' interpolation so cell edges stay sharp.

Printed (``targets.material: "printed"``): the same textures as matte prints, a Lambertian
diffuse BSDF (Cycles' Diffuse BSDF, roughness 0: matte paper has no specular highlight to
saturate a pixel) with albedo PRINT_WHITE_ALBEDO where the emissive texture is white and
PRINT_BLACK_ALBEDO where it is black. A disc is a white dot (the target, ``targets.size``
across) on a black disc PRINTED_RING_FACTOR times its diameter: the uncoded target of
close-range photogrammetry, whose black surround gives the dot its contrast whatever lies
behind it. ``build_surroundings`` adds what lights them: a textured background plane
behind the field and the scene's light. The geometry, and so the truth,
is the emissive scene's.
"""

import bpy
import numpy as np

from .. import boards
from ..core.rotation import frame_from_z
from ..target_geometry import QUIET_CELLS, board_outlines, marker_extent, target_frames, target_outlines

COLLECTION = "dltlab targets"
DISC_SEGMENTS = 96    # a disc's polygon: its area differs from the circle's by 0.07 %
MARKER_CELL_PX = 16   # texture pixels per marker cell ('Closest' keeps the edges sharp)
PRINT_WHITE_ALBEDO = 0.8    # matte white paper reflects about 80 % of the light
PRINT_BLACK_ALBEDO = 0.04   # a matte black print about 4 %
PRINTED_RING_FACTOR = 2.0   # a printed disc's black surround, in diameters of its white dot


def _collection(scene):
    col = bpy.data.collections.get(COLLECTION)
    if col is None:
        col = bpy.data.collections.new(COLLECTION)
    if col.name not in scene.collection.children:
        scene.collection.children.link(col)
    return col


def _remove_objects(name):
    """Remove the objects of collection ``name`` and the meshes or lights only they used;
    returns the collection (None where there is none)."""
    col = bpy.data.collections.get(name)
    if col is None:
        return None
    for obj in list(col.objects):
        data = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if data is not None and data.users == 0:
            (bpy.data.lights if isinstance(data, bpy.types.Light) else bpy.data.meshes).remove(data)
    return col


def clear(scene):
    _remove_objects(COLLECTION)


def _material(name, shader, colour, image=None, interpolation="Closest", **inputs):
    """A material of one shader node (``shader``: "ShaderNodeEmission" or
    "ShaderNodeBsdfDiffuse") with the node inputs ``inputs``, coloured the grey ``colour``
    or the image ``image`` (read with ``interpolation``, extended at its edges)."""
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:  # Blender 5 materials come with a node tree; use_nodes is deprecated
        mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    node = nt.nodes.new(shader)
    for k, v in inputs.items():
        node.inputs[k].default_value = v
    if image is None:
        node.inputs["Color"].default_value = (colour, colour, colour, 1)
        mat.diffuse_color = (colour, colour, colour, 1)  # Workbench shows this
    else:
        tex = nt.nodes.new("ShaderNodeTexImage")
        tex.image = image
        tex.interpolation = interpolation
        tex.extension = "EXTEND"
        nt.links.new(tex.outputs["Color"], node.inputs["Color"])
    nt.links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def _emission_material(name, image=None):
    """Pure emission of strength 1: white, or the marker's texture as is."""
    return _material(name, "ShaderNodeEmission", 1.0, image, Strength=1.0)


def print_albedo(arr):
    """An emissive texture (0 black, 1 white) as the albedo of its print."""
    return PRINT_BLACK_ALBEDO + (PRINT_WHITE_ALBEDO - PRINT_BLACK_ALBEDO) * np.asarray(arr, np.float32)


def _diffuse_material(name, albedo=None, image=None, interpolation="Closest"):
    """A matte print: Cycles' Diffuse BSDF at roughness 0 (Lambertian), its colour the
    grey ``albedo`` or the albedo image ``image`` (``print_albedo``)."""
    return _material(name, "ShaderNodeBsdfDiffuse", albedo, image, interpolation, Roughness=0.0)


def _printed_disc_mesh(segments=DISC_SEGMENTS):
    """A printed disc of diameter 1: the white dot (material slot 0) and its black ring out
    to PRINTED_RING_FACTOR (slot 1), sharing the dot's rim, so no face overlaps another."""
    mesh = bpy.data.meshes.new("dltlab printed disc")
    ang = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    rim = [(0.5 * np.cos(a), 0.5 * np.sin(a), 0.0) for a in ang]
    outer = [(0.5 * PRINTED_RING_FACTOR * np.cos(a), 0.5 * PRINTED_RING_FACTOR * np.sin(a), 0.0) for a in ang]
    dot = [(0, 1 + i, 1 + (i + 1) % segments) for i in range(segments)]
    ring = [(1 + i, 1 + segments + i, 1 + segments + (i + 1) % segments, 1 + (i + 1) % segments)
            for i in range(segments)]
    mesh.from_pydata([(0.0, 0.0, 0.0)] + rim + outer, [], dot + ring)
    for poly in mesh.polygons:
        poly.material_index = 0 if poly.index < segments else 1
    mesh.materials.append(_diffuse_material("dltlab printed dot", PRINT_WHITE_ALBEDO))
    mesh.materials.append(_diffuse_material("dltlab printed ring", PRINT_BLACK_ALBEDO))
    mesh.update()
    return mesh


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


def _marker_image(dictionary, marker_id, pack=True, printed=False):
    arr, cells = marker_image_array(dictionary, marker_id)
    return _packed_image(f"aruco {marker_id}", print_albedo(arr) if printed else arr, pack), cells


def _target_material(name, img, printed):
    return _diffuse_material(name, image=img) if printed else _emission_material(name, img)


def _board_object(b, dictionary, origin, k, pack=True, printed=False):
    """A ChArUco board as a textured quad in its pose (``boards``), emissive or printed."""
    arr, margin = boards.board_image(b, dictionary, boards.RASTER_PX_PER_SQUARE)
    img = _packed_image(f"charuco {k}", print_albedo(arr) if printed else arr, pack)
    x1, y1 = b["squares_x"] * b["square"] + margin, b["squares_y"] * b["square"] + margin
    corners = [(-margin, -margin), (x1, -margin), (x1, y1), (-margin, y1)]
    verts = boards.to_ground(b, corners) - origin
    mesh = bpy.data.meshes.new(f"charuco board {k}")
    mesh.from_pydata([tuple(v) for v in verts], [], [(0, 1, 2, 3)])
    uv = mesh.uv_layers.new(name="UVMap")
    for loop, (x, y) in zip(uv.data, corners):   # image row 0 is the board's top (y = -margin)
        loop.uv = ((x + margin) / (x1 + margin), 1.0 - (y + margin) / (y1 + margin))
    mesh.update()
    mesh.materials.append(_target_material(f"charuco {k}", img, printed))
    obj = bpy.data.objects.new(f"charuco board {k}", mesh)
    obj["dltlab_board"] = k
    return obj


def build(scene, sc, pack=True):
    """Create the scene's targets (local coordinates = ground - sc.origin), each in its
    frame (``target_geometry``). Returns objects. ``pack``: pack their textures into the
    .blend file (``_packed_image``). Printed targets (``sc.material``) are lit by what
    ``build_surroundings`` adds."""
    col = _collection(scene)
    clear(scene)
    objs = []
    printed = sc.material == "printed"
    if sc.target_kind == "charuco":
        for k, b in enumerate(sc.boards):
            obj = _board_object(b, sc.dictionary, sc.origin, k, pack, printed)
            col.objects.link(obj)
            objs.append(obj)
        return objs
    if sc.target_kind == "disc" and printed:
        mesh = _printed_disc_mesh()
    elif sc.target_kind == "disc":
        mesh, mat = _disc_mesh(), _emission_material("dltlab disc")
        mesh.materials.append(mat)
    for pid, P, R in zip(sc.ids, sc.points, target_frames(sc)):
        if sc.target_kind == "disc":
            obj = bpy.data.objects.new(f"target {pid}", mesh)
            scale = sc.target_size
        else:
            img, _ = _marker_image(sc.dictionary, pid, pack, printed)
            m = _square_mesh(f"marker {pid}")
            m.materials.append(_target_material(f"marker {pid}", img, printed))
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


# -- what lights printed targets: the background plane and the scene's light
SURROUNDINGS = "dltlab surroundings"   # a collection of its own: the targets' stays targets only
BACKGROUND_ALBEDO = 0.18        # mid grey (the photographer's 18 % card) ...
BACKGROUND_CONTRAST = 0.35      # ... times 1 + this times a seeded noise of unit deviation ...
BACKGROUND_ALBEDO_RANGE = (0.08, 0.36)   # ... clipped: darker than white paper, brighter than black ink
BACKGROUND_SEED = 0             # the texture is the same in every printed scene
BACKGROUND_TEXEL_PX = 4         # a texel of the noise images to about this many pixels
BACKGROUND_BLUR_TEXELS = 1.0    # the noise is smoothed over this many texels (a print, not sensor noise)
BACKGROUND_MAX_TEXELS = 2048
BACKGROUND_GAP = 0.1            # the plane lies this share of the farthest target's depth behind it
BACKGROUND_MARGIN = 1.5         # the plane covers the frame's field of view this many times (a lens widens it)
LIGHT_CONE_DEG = (10.0, 30.0)   # the light's direction off the targets' mean normal: see light_direction
SUN_ANGLE_DEG = 0.53            # the sun's angular diameter: shadows with a slight penumbra
AREA_SIZE = 0.25                # an area light's diameter, of its distance (a soft box)
# a Lambertian emitter of power P lights a surface facing it at distance d (on its axis, d
# large against its size) with P / (pi d^2)
AREA_POWER_PER_IRRADIANCE = np.pi


def light_direction(sc) -> np.ndarray:
    """The unit ground vector from the field towards the scene's light (``sc.light``).

    Drawn from the light's seed, uniformly in solid angle between LIGHT_CONE_DEG[0] and
    LIGHT_CONE_DEG[1] off the targets' mean unit normal: every target facing within 60 deg
    of that mean is lit on its front face at 60 deg incidence or less, and none is lit
    along its own line of sight, whose shadow the target itself would hide from the camera."""
    n = sc.target_normals()
    n = n / np.linalg.norm(n, axis=1)[:, None]
    axis = n.sum(axis=0)
    rng = np.random.default_rng(int(sc.light["seed"]))
    lo, hi = np.radians(LIGHT_CONE_DEG)
    cos_t = rng.uniform(np.cos(hi), np.cos(lo))
    az = rng.uniform(0.0, 2 * np.pi)
    s = np.sqrt(1.0 - cos_t ** 2)
    return frame_from_z(axis, sc.eop.R_image_to_ground[:, 1]) @ np.array([s * np.cos(az), s * np.sin(az), cos_t])


def _outlines(sc):
    """(M, 3) every printed outline point in the ground: each disc's black ring, marker and board."""
    if sc.target_kind == "charuco":
        return board_outlines(sc).reshape(-1, 3)
    out = target_outlines(sc)
    if sc.target_kind == "disc":
        out = sc.points[:, None] + PRINTED_RING_FACTOR * (out - sc.points[:, None])
    return out.reshape(-1, 3)


def background_quad(sc) -> tuple[np.ndarray, float]:
    """((4, 3) the ground corners of the background plane, its depth along the declared
    camera's optical axis). It faces the declared camera, normal to its axis, BACKGROUND_GAP
    of the farthest outline's depth behind it (no target touches it), and is wide enough to
    cover BACKGROUND_MARGIN times the frame's field of view there."""
    R, C = sc.eop.R_image_to_ground, sc.eop.centre
    depth = float(((_outlines(sc) - C) @ -R[:, 2]).max()) * (1 + BACKGROUND_GAP)
    iop = sc.iop
    half_mm = 0.5 * max(sc.width_px, sc.height_px) * sc.pitch_mm + max(abs(iop.xp), abs(iop.yp))
    half = BACKGROUND_MARGIN * depth * half_mm / min(iop.cx, iop.cy)
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * half
    return C - depth * R[:, 2] + corners @ R[:, :2].T, depth


def background_albedo(texels) -> np.ndarray:
    """(texels, texels) the background's albedo: BACKGROUND_ALBEDO modulated by noise seeded
    with BACKGROUND_SEED and smoothed over BACKGROUND_BLUR_TEXELS, clipped to BACKGROUND_ALBEDO_RANGE."""
    import cv2

    noise = np.random.default_rng(BACKGROUND_SEED).standard_normal((texels, texels)).astype(np.float32)
    noise = cv2.GaussianBlur(noise, (0, 0), BACKGROUND_BLUR_TEXELS, borderType=cv2.BORDER_REFLECT)
    noise /= noise.std()
    return np.clip(BACKGROUND_ALBEDO * (1 + BACKGROUND_CONTRAST * noise), *BACKGROUND_ALBEDO_RANGE)


def _clear_surroundings():
    col = _remove_objects(SURROUNDINGS)
    if col is not None:
        bpy.data.collections.remove(col)    # an emissive scene applied over a printed one keeps nothing of it


def build_surroundings(scene, sc, pack=True):
    """For printed targets, the background plane (``background_quad``, textured with
    ``background_albedo``) and the scene's light (``sc.light``; ``light_direction``), in
    the SURROUNDINGS collection; for emissive ones nothing (an earlier printed scene's are
    removed). Returns the objects.

    A sun of strength S (W/m^2) lights a surface facing it with irradiance S. An area light
    (a disc AREA_SIZE of its distance across) stands at the declared camera's distance from
    the targets' centroid, its power set so that its irradiance there is the same S, so
    ``light.strength`` means the same for both: it falls off across the field as the
    inverse square of the distance to the light."""
    _clear_surroundings()
    if sc.material != "printed":
        return []
    col = bpy.data.collections.get(SURROUNDINGS) or bpy.data.collections.new(SURROUNDINGS)
    if col.name not in scene.collection.children:
        scene.collection.children.link(col)
    quad, depth = background_quad(sc)
    side_px = float(np.linalg.norm(quad[1] - quad[0])) / depth * sc.iop.cx / sc.pitch_mm
    texels = int(np.clip(np.ceil(side_px / BACKGROUND_TEXEL_PX), 16, BACKGROUND_MAX_TEXELS))
    img = _packed_image("dltlab background", background_albedo(texels), pack)
    mesh = bpy.data.meshes.new("dltlab background")
    mesh.from_pydata([tuple(v) for v in quad - sc.origin], [], [(0, 1, 2, 3)])
    uv = mesh.uv_layers.new(name="UVMap")
    for loop, co in zip(uv.data, [(0, 0), (1, 0), (1, 1), (0, 1)]):
        loop.uv = co
    mesh.update()
    # 'Linear': the texture is a smooth print, and no texel edge should read as a target's edge
    mesh.materials.append(_diffuse_material("dltlab background", image=img, interpolation="Linear"))
    background = bpy.data.objects.new("dltlab background", mesh)
    col.objects.link(background)

    L = sc.light
    d = light_direction(sc)
    centroid = sc.points.mean(axis=0)
    distance = float(np.linalg.norm(sc.eop.centre - centroid))
    data = bpy.data.lights.new("dltlab light", "SUN" if L["kind"] == "sun" else "AREA")
    data.use_shadow = True
    if L["kind"] == "sun":
        data.energy = float(L["strength"])
        data.angle = np.radians(SUN_ANGLE_DEG)
    else:
        data.shape = "DISK"
        data.size = AREA_SIZE * distance
        data.energy = float(L["strength"]) * AREA_POWER_PER_IRRADIANCE * distance ** 2
    light = bpy.data.objects.new("dltlab light", data)
    M = np.eye(4)
    M[:3, :3] = frame_from_z(d, sc.eop.R_image_to_ground[:, 1])   # a light shines along its -z
    M[:3, 3] = centroid + distance * d - sc.origin
    light.matrix_world = _matrix(M)
    light.visible_camera = False      # an area light in the frame would be a bright patch no target explains
    col.objects.link(light)
    return [background, light]


def _matrix(M):
    import mathutils

    return mathutils.Matrix(M.tolist())
