"""The scene file's render block reaches Cycles: adaptive sampling by default and with a
threshold, fixed samples where a scene gives samples alone (Save scene writing it back:
tests/ui/test_addon.py; the rules: tests/test_scene_file.py)."""

import copy

from dltlab import scene_file
from dltlab.blender import build


def _scene(**render):
    d = copy.deepcopy(scene_file.seed_scene_dict("exp1"))
    d["render"].update(render)
    return scene_file.validate(d, "seed-exp1")


def test_samples_alone_are_fixed():
    bscene, _ = build.fresh_scene(_scene(samples=64))
    assert bscene.cycles.samples == 64
    assert not bscene.cycles.use_adaptive_sampling


def test_the_default_is_adaptive():
    bscene, _ = build.fresh_scene(_scene())
    c = bscene.cycles
    assert c.use_adaptive_sampling and c.samples == scene_file.DEFAULT_SAMPLES
    assert c.adaptive_min_samples == scene_file.DEFAULT_MIN_SAMPLES
    assert abs(c.adaptive_threshold - scene_file.DEFAULT_ADAPTIVE_THRESHOLD) < 1e-9


def test_adaptive_sampling_from_the_scene_file():
    sc = _scene(samples=128, adaptive_threshold=0.005, min_samples=4)
    bscene, _ = build.fresh_scene(sc)
    c = bscene.cycles
    assert c.use_adaptive_sampling and c.samples == 128 and c.adaptive_min_samples == 4
    assert abs(c.adaptive_threshold - 0.005) < 1e-9
