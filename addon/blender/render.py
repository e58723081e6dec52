"""Render settings and the render call (needs bpy).

Cycles on the CPU by default: black world, no denoising, no adaptive sampling, fixed seed,
emission only (no bounces needed), 'Raw' view transform so pixel values are the linear
emission (0 or 1, anti-aliased by Cycles' pixel filter), written as a 16-bit grey PNG.
Printed targets (``configure``'s ``material``) add diffuse bounces and keep the rest.
Workbench (flat lighting, material/texture colour, 32 AA samples) is a fast preview; its
sub-pixel behaviour differs: it is biased by about 0.1 px (``benchmarks/accuracy.py``).
"""

import contextlib
import os
import sys
import time
from pathlib import Path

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
PRINTED_DIFFUSE_BOUNCES = 4   # printed targets: light from the background onto the targets and back


def configure(scene, engine="CYCLES", samples=16, seed=0, threads=0, adaptive_threshold=0.0, min_samples=0,
              material="emissive"):
    """Set the render up for a check: see the module docstring. ``samples`` is Cycles'
    samples per pixel, the most of them when ``adaptive_threshold`` > 0 turns Cycles'
    adaptive sampling on (stop a pixel once its noise estimate is below the threshold, after
    at least ``min_samples``; 0 lets Cycles choose).

    ``material`` "printed" (``targets``): the light transport of matte prints under the
    scene's light, the world still black (the one light and what the prints and the
    background reflect light the scene, so a shadow is dark): PRINTED_DIFFUSE_BOUNCES
    diffuse bounces, no glossy, transmission or volume bounces (every material is diffuse),
    no caustics; the view transform stays 'Raw', so pixels are linear radiance."""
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
        if material == "printed":
            c.max_bounces = c.diffuse_bounces = PRINTED_DIFFUSE_BOUNCES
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


def _border(r, x0, y0, x1, y1, width_px, height_px):
    """Cycles' render border on the pixel box [x0, x1) x [y0, y1) (v down), cropped to it.
    Blender takes the border as fractions (y up) and truncates fraction x size to whole
    pixels, so each bound is set a quarter pixel past its pixel edge."""
    r.use_border = True
    r.use_crop_to_border = True
    r.border_min_x, r.border_max_x = (x0 + 0.25) / width_px, min(1.0, (x1 + 0.25) / width_px)
    r.border_min_y, r.border_max_y = (height_px - y1 + 0.25) / height_px, min(1.0, (height_px - y0 + 0.25) / height_px)


def render_regions(scene, plan, tmp_dir):
    """Render the regions of ``plan`` (``check.regions.Plan``: pixel boxes [x0, y0, x1, y1)),
    each with Cycles' render border cropped to it, and composite each one's own target
    boxes into an otherwise black frame (the same pixels as a whole-frame render). Returns
    (the (H, W) uint16 composite, the seconds of the render calls); ``write_png`` writes it
    as ``render_still`` would.

    Persistent data is on while the regions render: Cycles then builds the scene once, not
    once per region (a region's fixed cost falls from about 31 ms to 5 ms on closerange-aruco;
    ``benchmarks/render_efficiency.py`` measures the whole), and the pixels are the same
    (``tests/blender/test_region_render.py``)."""
    import cv2
    import numpy as np

    r = scene.render
    W, H = r.resolution_x, r.resolution_y
    frame = np.zeros((H, W), np.uint16)
    tile = Path(tmp_dir) / "region.png"
    total = 0.0
    persistent = r.use_persistent_data
    r.use_persistent_data = True
    try:
        for k, (x0, y0, x1, y1) in enumerate(plan.regions):
            _border(r, int(x0), int(y0), int(x1), int(y1), W, H)
            total += render_still(scene, tile)
            crop = cv2.imread(str(tile), cv2.IMREAD_UNCHANGED)
            if crop is None or crop.shape != (y1 - y0, x1 - x0):
                raise RuntimeError(f"the region [{x0}, {y0}, {x1}, {y1}) rendered as "
                                   f"{None if crop is None else crop.shape}, not {(y1 - y0, x1 - x0)}")
            for bx0, by0, bx1, by1 in plan.boxes[plan.owner == k]:
                frame[by0:by1, bx0:bx1] = crop[by0 - y0:by1 - y0, bx0 - x0:bx1 - x0]
    finally:
        r.use_border = False
        r.use_crop_to_border = False
        r.use_persistent_data = persistent
        tile.unlink(missing_ok=True)
    return frame, total


def write_png(path, frame):
    """A composite (``render_regions``) as a 16-bit grey PNG at ``path``, atomically."""
    import cv2

    from ..atomic import write_with

    write_with(path, lambda tmp: cv2.imwrite(str(tmp), frame))


def render_coarse(scene, tmp_dir, percent, samples):
    """The whole frame at ``percent`` of its resolution with ``samples`` fixed samples (the
    region path's coarse pass), as floats of full white 1; the scene's settings are
    restored after. Returns (image, seconds)."""
    import cv2

    from ..errors import SetupError

    r, c = scene.render, scene.cycles
    keep = (r.resolution_percentage, c.samples, c.use_adaptive_sampling)
    path = Path(tmp_dir) / "coarse.png"
    try:
        r.resolution_percentage = percent
        if r.engine == "CYCLES":
            c.samples, c.use_adaptive_sampling = samples, False
        t = render_still(scene, path)
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise SetupError(f"Blender wrote the coarse pass {path}, and OpenCV cannot read it back")
        return img.astype(float) / 65535.0, t
    finally:
        path.unlink(missing_ok=True)
        r.resolution_percentage = keep[0]
        if r.engine == "CYCLES":
            c.samples, c.use_adaptive_sampling = keep[1], keep[2]
