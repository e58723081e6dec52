"""The region path's plan (``dltlab.check.regions``), without Blender: boxes around every
target's image, merged to a cheaper cover, and the coarse pass's test."""

import json
from pathlib import Path

import numpy as np
import pytest

from dltlab import scene_file
from dltlab.check import regions
from dltlab.core.frames import project_to_pixels

ROOT = Path(__file__).resolve().parents[2]


def _counts(plan, shape):
    """How many regions of ``plan`` cover each pixel of a frame of ``shape`` (H, W)."""
    c = np.zeros(shape, int)
    for x0, y0, x1, y1 in plan:
        c[y0:y1, x0:x1] += 1
    return c


def _inside(box, region):
    return region[0] <= box[0] and region[1] <= box[1] and box[2] <= region[2] and box[3] <= region[3]


@pytest.mark.parametrize("seed", range(6))
def test_the_plan_renders_every_box_whole_and_costs_no_more(seed):
    """Seeded fields of boxes, sparse to crowded (overlapping): every box lies whole in the
    region that supplies it, boxes that overlap share that region (a render border never
    cuts a target), no pixel comes from two regions, the plan costs no more than its
    groups rendered apart or than the boxes' bounding box, and it is the same every time."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 60)) if seed < 4 else 150
    xy = rng.uniform(0, 2000 if seed < 4 else 600, (n, 2)).astype(int)
    wh = rng.integers(4, 150, (n, 2))
    boxes = np.column_stack([xy, xy + wh])
    plan = regions.plan(boxes)
    assert np.array_equal(plan.boxes, boxes) and len(plan.owner) == n
    for b, o in zip(plan.boxes, plan.owner):
        assert _inside(b, plan.regions[o])
    for i in range(n):
        for j in range(i + 1, n):
            if regions._overlap(boxes[i], boxes[j]):
                assert plan.owner[i] == plan.owner[j]
    supplied = sum((_counts(plan.boxes[plan.owner == k], (2200, 2200)) > 0).astype(int) for k in range(len(plan)))
    assert supplied.max() == 1
    groups = regions.plan(boxes, overhead_px=0)       # no merging: one region per group
    bound = np.array([[*boxes[:, :2].min(0), *boxes[:, 2:].max(0)]])
    assert regions.cost_px(plan) <= min(regions.cost_px(bound), regions.cost_px(groups))
    assert np.array_equal(plan.regions, regions.plan(boxes).regions)                    # deterministic


def test_a_crowd_is_not_one_box_round_it():
    """Chains of overlapping boxes along two edges of a large empty frame: each chain a group
    rendered whole, but the groups' regions overlap rather than merge into the box round all."""
    chain_x = [[100 * k, 0, 100 * k + 120, 120] for k in range(30)]
    chain_y = [[0, 200 + 100 * k, 120, 200 + 100 * k + 120] for k in range(28)]
    plan = regions.plan(chain_x + chain_y)
    assert len(plan) == 2 and regions.share(plan, 3200, 3200) < 0.1
    # one box joining the chains makes them one group: then it is the box round both
    assert regions.share(regions.plan(chain_x + chain_y + [[110, 110, 210, 210]]), 3200, 3200) > 0.8


def test_far_boxes_stay_apart_and_near_ones_merge():
    far = regions.plan([[0, 0, 10, 10], [1000, 1000, 1010, 1010]])
    assert len(far) == 2
    near = regions.plan([[0, 0, 10, 10], [12, 0, 22, 10]])
    assert near.regions.tolist() == [[0, 0, 22, 10]] and near.owner.tolist() == [0, 0]
    assert len(regions.plan([[0, 0, 10, 10], [12, 0, 22, 10]], overhead_px=0)) == 2


@pytest.mark.parametrize("name", ["seed-exp1", "distorted-field", "occluded-markers", "charuco-pair"])
def test_every_targets_image_lies_in_its_box(name):
    sc = scene_file.load(ROOT / "scenes" / f"{name}.json")
    boxes = regions.target_boxes(sc, sc.iop, sc.eop, sc.dist)
    plan = regions.plan(boxes)
    uv = project_to_pixels(sc.points, sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm, sc.dist)
    count = _counts(plan.boxes, (sc.height_px, sc.width_px))
    m = regions.MARGIN_PX
    for p in uv.uv[uv.visible]:
        x, y = int(np.floor(p[0] + 0.5)), int(np.floor(p[1] + 0.5))
        assert (count[max(0, y - m + 1):y + m, max(0, x - m + 1):x + m] >= 1).all()
    assert regions.share(plan, sc.width_px, sc.height_px) < 0.5


def test_a_target_behind_the_camera_gets_no_box():
    d = json.loads((ROOT / "tests" / "data" / "small-discs.json").read_text())
    sc = scene_file.validate(d, "small")
    n = len(regions.target_boxes(sc, sc.iop, sc.eop))
    C = sc.eop.centre
    behind = sc.points.copy()
    behind[0] = C + (C - sc.points[0])          # mirrored through the perspective centre
    sc2 = type(sc)(**{**sc.__dict__, "points": behind})
    assert len(regions.target_boxes(sc2, sc.iop, sc.eop)) == n - 1


def test_the_coarse_test_finds_only_what_is_outside():
    plan = regions.plan([[100, 100, 150, 200], [140, 100, 200, 200]])
    coarse = np.zeros((60, 80))                       # a 25 % pass of 320 x 240
    coarse[30, 40] = 0.5                              # full-frame (161.5, 121.5): inside
    assert len(regions.escaped(coarse, plan, 320, 240)) == 0
    coarse[5, 70] = 0.2                               # far outside
    esc = regions.escaped(coarse, plan, 320, 240)
    assert esc.tolist() == [[281.5, 21.5]]
    coarse[5, 70] = regions.ESCAPE_LEVEL / 2          # below the level: not an emitter
    assert len(regions.escaped(coarse, plan, 320, 240)) == 0
