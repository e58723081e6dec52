"""A camera moving through the exposure, with a rolling shutter, in Blender (needs bpy):
Cycles' motion blur and rolling shutter from the model of ``dltlab.motion``.

Blender's time is set to one frame per second (fps 1), so its shutter, in frames, is the
shutter interval in seconds (``Motion.shutter_s``: the first row's opening to the last
row's close), centred on the current frame. The camera is keyframed at the shutter's
opening, middle and close with the linear model's poses: the three times Blender hands
Cycles the camera at, between which Cycles interpolates (``dltlab.motion``). With a
readout time Cycles' rolling shutter runs top to bottom, each row exposed for
rolling_shutter_duration = exposure / shutter of the interval. At the current frame the
camera is the mid-exposure pose, which ``camera.read_camera`` reads back.
"""

from ...motion import Motion
from .pose import set_pose

FPS = 1   # one frame per second: Blender's shutter and keyframe times are in seconds


def apply(scene, cam_obj, eop, origin, motion: Motion | None):
    """Motion blur and the rolling shutter for ``motion`` (None: a still camera, as
    before), the camera keyframed about ``eop`` at the current frame."""
    r = scene.render
    if motion is None:
        r.use_motion_blur = False
        return
    r.fps, r.fps_base = FPS, 1.0
    r.use_motion_blur = True
    r.motion_blur_position = "CENTER"
    r.motion_blur_shutter = motion.shutter_s * FPS
    c = scene.cycles
    if motion.readout_s > 0:
        c.rolling_shutter_type = "TOP"
        c.rolling_shutter_duration = motion.rolling_shutter_duration
    else:
        c.rolling_shutter_type = "NONE"
    cam_obj.animation_data_clear()
    f0 = scene.frame_current
    for t in motion.keyframe_times_s():
        set_pose(cam_obj, motion.linear_pose(eop, t), origin)
        cam_obj.keyframe_insert("location", frame=f0 + t * FPS)
        cam_obj.keyframe_insert("rotation_euler", frame=f0 + t * FPS)
    scene.frame_set(f0)
