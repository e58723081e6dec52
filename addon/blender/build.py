"""A validated scene (``scene_file.Scene``) into a Blender scene (needs bpy): the camera,
the targets and the render settings. The command line builds a fresh scene
(``fresh_scene``); the add-on applies a scene file to the user's own (``apply_scene``)."""

import bpy

from ..motion import Motion
from . import camera, render, targets
from .camera import motion as camera_motion


def fresh_scene(sc):
    """A new Blender session state (factory settings, empty) holding ``sc``.
    Returns (bpy scene, camera object)."""
    with render.stdout_to_stderr():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    return scene, apply_scene(sc, scene, pack=False)


def apply_scene(sc, scene, cam=None, pack=True):
    """Put ``sc`` into ``scene``: its camera (``cam``, or a new one made the scene's camera),
    targets and render settings. Returns the camera object. ``pack``: pack the target
    textures into the .blend (the add-on's scenes are saved; a fresh scene is not)."""
    if cam is None:
        cam = camera.new_camera(scene)
    scene.camera = cam
    camera.place(cam, scene, sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm, sc.origin, sc.camera_model,
                 sc.dist, sc.aperture)
    bpy.context.view_layer.update()
    targets.build(scene, sc, pack)
    targets.build_surroundings(scene, sc, pack)    # printed targets' background and light; else none
    camera.clip_to(cam, sc.points - sc.origin)
    render.configure(scene, sc.engine, sc.samples, sc.seed, sc.threads, sc.adaptive_threshold, sc.min_samples,
                     sc.material)
    camera_motion.apply(scene, cam, sc.eop, sc.origin, scene_motion(sc))
    bpy.context.view_layer.update()
    return cam


def scene_motion(sc):
    """The scene's camera.motion as a ``motion.Motion``, or None for a still camera."""
    return Motion.from_block(sc.motion) if sc.motion else None


def move_camera(cam, eop, sc):
    """Only the pose changes (a dataset view): set it, update, re-fit the clip range."""
    camera.set_pose(cam, eop, sc.origin)
    camera_motion.apply(cam.users_scene[0], cam, eop, sc.origin, scene_motion(sc))
    bpy.context.view_layer.update()
    camera.clip_to(cam, sc.points - sc.origin)
