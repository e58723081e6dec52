"""``dltlab check`` with a sensor (``camera.sensor``): render.png is the sensor's image
(view 0's noise) of the render, on the region path and the whole frame, detection runs on
it, report.json and report.md record the sensor; a scene without the key writes the
render's own PNG (the region composite byte for byte, Blender's whole frame but for the
date and render time it stamps). Real Blender renders, small:
small-discs at 320x240, 8 samples. A bit_depth of 10 exits 2 with one line (no render)."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from dltlab import scene_file, sensor

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"
DLTLAB = str(Path(sys.executable).with_name("dltlab"))


def small(sensor_block=None):
    """small-discs at 320x240 (the same field of view), 8 samples, with ``sensor_block``."""
    d = json.loads(SMALL.read_text())
    d["camera"].update(width_px=320, height_px=240, pixel_pitch_mm=0.08)
    if sensor_block is not None:
        d["camera"]["sensor"] = sensor_block
    d["render"]["samples"] = 8
    return scene_file.validate(d, "small discs at 320x240")


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    """{full_frame: the bytes of the render path's own render.png} of the scene without a
    sensor: the whole frame (``render.render_still``) and the region path
    (``loop._render_regions``, the coarse pass and the composite), as the check wrote
    them before sensors existed. Blender's whole-frame PNG carries the date and the render
    time (``_untimed``), so it is compared without them."""
    from dltlab.blender import build, camera, render
    from dltlab.check import loop

    d = tmp_path_factory.mktemp("renders")
    sc = small()
    bscene, cam = build.fresh_scene(sc)
    iop, eop, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
    (d / "whole").mkdir()
    render.render_still(bscene, d / "whole" / "render.png")
    (d / "regions").mkdir()
    _, path = loop._render_regions(sc, bscene, d / "regions", iop, eop, camera.read_distortion(cam))
    assert path["path"] == "regions"
    return {True: (d / "whole" / "render.png").read_bytes(), False: (d / "regions" / "render.png").read_bytes()}


def _check(sc, out, full_frame):
    from dltlab.check.loop import run_check

    return run_check(scene_obj=sc, out_dir=out, progress=False, full_frame=full_frame)


def _decode(data):
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)


def _chunks(data):
    """[(type, payload)] of a PNG's chunks."""
    out, i = [], 8
    while i < len(data):
        n = int.from_bytes(data[i:i + 4], "big")
        out.append((data[i + 4:i + 8], data[i + 8:i + 8 + n]))
        i += 12 + n
    return out


def _untimed(data):
    """A PNG's chunks but its tEXt ones: Blender stamps the date and the render time there,
    so two renders of one scene differ in them and nowhere else."""
    return [c for c in _chunks(data) if c[0] != b"tEXt"]


@pytest.mark.blender
@pytest.mark.parametrize("full_frame", [False, True], ids=["regions", "full-frame"])
def test_a_scene_without_a_sensor_writes_the_renders_own_png(renders, full_frame, tmp_path):
    rep = _check(small(), tmp_path, full_frame)
    assert rep["render_path"]["path"] == ("full frame" if full_frame else "regions")
    got = (tmp_path / "render.png").read_bytes()
    if full_frame:       # Blender's own file, its stamps kept: not written again by OpenCV
        assert {k for k, _ in _chunks(got)} >= {b"tEXt", b"eXIf"} and _untimed(got) == _untimed(renders[True])
    else:                # OpenCV's encoding of the composite, which carries no time: every byte
        assert got == renders[False]
    assert "sensor" not in rep and "Sensor:" not in (tmp_path / "report.md").read_text()


@pytest.mark.blender
@pytest.mark.parametrize("bits,full_frame", [(12, False), (8, True)], ids=["12bit-regions", "8bit-full-frame"])
def test_a_sensor_check_renders_the_sensors_image_and_records_it(renders, bits, full_frame, tmp_path):
    block = {"full_well_e": 20000, "read_noise_e": 5, "bit_depth": bits, "seed": 7}
    sc = small(block)
    rep = _check(sc, tmp_path, full_frame)
    got = cv2.imread(str(tmp_path / "render.png"), cv2.IMREAD_UNCHANGED)
    ideal = _decode(renders[full_frame])
    assert got.dtype == (np.uint8 if bits == 8 else np.uint16) and got.shape == ideal.shape == (240, 320)
    assert np.array_equal(got, sensor.apply(ideal, sc.sensor, view=0))     # view 0's noise on the render
    assert not np.array_equal(sensor.linear_of(got), sensor.linear_of(ideal))
    assert rep["sensor"] == sensor.record(sc.sensor, view=0)
    on_disk = json.loads((tmp_path / "report.json").read_text())
    assert on_disk["sensor"] == rep["sensor"] and on_disk["sensor"]["bit_depth"] == bits
    md = (tmp_path / "report.md").read_text()
    assert sum(ln.startswith("Sensor: full well 20000 e-, read noise 5 e-") for ln in md.splitlines()) == 1
    # detection ran on the sensor's image and found the targets in it
    assert rep["targets"]["detected"] >= 20 and "detection_rms_px" in rep


@pytest.mark.blender
def test_noise_free_checks_observe_no_image_and_record_no_sensor(tmp_path):
    """--noise-free observes the true projections, not a render: there is no image for the
    sensor to act on, and the report does not claim one."""
    from dltlab.check.loop import run_check

    rep = run_check(scene_obj=small({"full_well_e": 20000, "read_noise_e": 5, "bit_depth": 12}), out_dir=tmp_path,
                    progress=False, noise_free=True)
    assert "sensor" not in rep and not (tmp_path / "render.png").exists()


def test_a_bit_depth_of_10_exits_2_with_one_line(tmp_path):
    d = json.loads(SMALL.read_text())
    d["camera"]["sensor"] = {"full_well_e": 20000, "read_noise_e": 5, "bit_depth": 10}
    scene = tmp_path / "bad.json"
    scene.write_text(json.dumps(d))
    p = subprocess.run([DLTLAB, "check", "--scene", str(scene), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=300)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert "camera.sensor.bit_depth" in lines[0] and "10" in lines[0]
    assert not (tmp_path / "out" / "report.json").exists()
