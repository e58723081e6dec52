"""Render settings and the render call (needs bpy).

Cycles on the CPU by default: black world, no denoising, no adaptive sampling, fixed seed,
emission only (no bounces needed), 'Raw' view transform so pixel values are the linear
emission (0 or 1, anti-aliased by Cycles' pixel filter), written as a 16-bit grey PNG.
Workbench (flat lighting, material/texture colour, 32 AA samples) is a fast preview; its
sub-pixel behaviour differs: it is biased by about 0.1 px (``benchmarks/accuracy.py``).
"""

import contextlib
import os
import sys
import time

import bpy


@contextlib.contextmanager
def stdout_to_stderr():
    """Send what Blender's C code prints (render progress) to stderr, so stdout stays ours
    (``--json`` prints one object there). Works at the file-descriptor level."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


PNG_COMPRESSION = 15      # percent: fast to write, and lossless like any PNG
PIXEL_FILTER_WIDTH = 1.5  # Cycles' default Blackman-Harris width, in pixels
WORKBENCH_AA = "32"       # Workbench's anti-aliasing samples


def configure(scene, engine="CYCLES", samples=16, seed=0, threads=0, adaptive_threshold=0.0, min_samples=0):
    """Set the render up for a check: see the module docstring. ``samples`` is Cycles'
    samples per pixel, the most of them when ``adaptive_threshold`` > 0 turns Cycles'
    adaptive sampling on (stop a pixel once its noise estimate is below the threshold, after
    at least ``min_samples``; 0 lets Cycles choose)."""
    r = scene.render
    r.engine = engine
    r.film_transparent = False
    r.use_border = False
    r.use_persistent_data = False
    r.image_settings.file_format = "PNG"
    r.image_settings.color_mode = "BW"
    r.image_settings.color_depth = "16"
    r.image_settings.compression = PNG_COMPRESSION
    r.threads_mode = "FIXED" if threads else "AUTO"
    if threads:
        r.threads = threads
    vs = scene.view_settings
    vs.view_transform = "Raw"
    vs.look = "None"
    vs.exposure = 0.0
    vs.gamma = 1.0
    scene.sequencer_colorspace_settings.name = "Non-Color"
    world = scene.world or bpy.data.worlds.new("dltlab world")
    scene.world = world
    if world.node_tree is None:  # Blender 5 worlds have node trees; use_nodes is deprecated
        world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    if bg is not None:
        bg.inputs["Color"].default_value = (0, 0, 0, 1)
        bg.inputs["Strength"].default_value = 0.0
    world.color = (0, 0, 0)
    if engine == "CYCLES":
        c = scene.cycles
        c.device = "CPU"
        c.samples = samples
        c.seed = seed
        c.use_animated_seed = False
        c.use_denoising = False
        c.use_adaptive_sampling = adaptive_threshold > 0
        if adaptive_threshold > 0:
            c.adaptive_threshold = adaptive_threshold
            c.adaptive_min_samples = min_samples
        c.max_bounces = 0
        c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = c.volume_bounces = 0
        c.transparent_max_bounces = 0
        c.caustics_reflective = c.caustics_refractive = False
        c.pixel_filter_type = "BLACKMAN_HARRIS"
        c.filter_width = PIXEL_FILTER_WIDTH
        c.use_light_tree = False
    else:
        d = scene.display
        d.render_aa = WORKBENCH_AA
        sh = d.shading
        sh.light = "FLAT"
        sh.color_type = "TEXTURE"
        sh.background_type = "WORLD"
        sh.show_object_outline = False
        sh.show_specular_highlight = False
        sh.show_cavity = False
        sh.show_shadows = False


def render_still(scene, path):
    """Render the scene's camera to ``path`` (16-bit PNG). Returns the render call's seconds."""
    scene.render.filepath = str(path)
    with stdout_to_stderr():
        t = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        return time.perf_counter() - t
