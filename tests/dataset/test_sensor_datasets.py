"""``dltlab dataset`` with a sensor (``camera.sensor``) and --jpeg-quality: each view is
the JPEG of the sensor's image of the render, byte for byte; the truth records both and
names the .jpg; ``verify``, a resume and the COLMAP and OpenCV exports use that name; the
detections are of the decoded JPEG; an 8-bit sensor writes 8-bit PNGs; a dataset with
neither records neither. Real Blender renders, small: small-discs at 320x240, 3 views, 8
samples. Bad --jpeg-quality values exit 2 with one line (no render)."""

import json
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from dltlab import scene_file, sensor

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"
DLTLAB = str(Path(sys.executable).with_name("dltlab"))
VIEWS = 3
QUALITY = 90
SENSOR = {"full_well_e": 20000, "read_noise_e": 5, "bit_depth": 12, "seed": 3}


def run(*args, timeout=600):
    return subprocess.run([DLTLAB, "dataset", *map(str, args)], capture_output=True, text=True, timeout=timeout)


def small_scene(folder, name, sensor_block=None):
    """small-discs at 320x240 (the same field of view), 8 samples, with ``sensor_block``."""
    s = json.loads(SMALL.read_text())
    s["name"] = name
    s["camera"].update(width_px=320, height_px=240, pixel_pitch_mm=0.08)
    if sensor_block is not None:
        s["camera"]["sensor"] = sensor_block
    s["render"]["samples"] = 8
    path = Path(folder) / f"{name}.json"
    path.write_text(json.dumps(s))
    return path


def truths(folder):
    return [json.loads((Path(folder) / "views" / f"{v:06d}.json").read_text()) for v in range(VIEWS)]


def _dataset(tmp_path_factory, name, sensor_block, *options):
    d = tmp_path_factory.mktemp(name)
    out = d / "ds"
    p = run("--scene", small_scene(d, name, sensor_block), "--views", VIEWS, "--out", out, "--seed", 4, *options)
    assert p.returncode == 0, p.stderr[-2000:]
    return out


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    return _dataset(tmp_path_factory, "plain", None)


@pytest.fixture(scope="module")
def noisy(tmp_path_factory):
    return _dataset(tmp_path_factory, "noisy", SENSOR, "--jpeg-quality", QUALITY)


@pytest.mark.blender
def test_a_sensor_jpeg_dataset_verifies_and_holds_jpegs(noisy):
    p = run("verify", noisy)
    assert p.returncode == 0 and "OK" in p.stdout, p.stdout
    assert sorted(f.name for f in (noisy / "views").glob("*.jpg")) == [f"{v:06d}.jpg" for v in range(VIEWS)]
    assert not list((noisy / "views").glob("*.png"))
    cfg = json.loads((noisy / "dataset.json").read_text())
    assert cfg["jpeg_quality"] == QUALITY and cfg["scene"]["camera"]["sensor"] == SENSOR
    files = json.loads((noisy / "manifest.json").read_text())["files"]
    assert all(f"views/{v:06d}.jpg" in files for v in range(VIEWS))


@pytest.mark.blender
def test_verify_refuses_a_truth_naming_another_image(noisy, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(noisy, bad)
    t = json.loads((bad / "views" / "000001.json").read_text())
    t["image"] = "000001.png"
    (bad / "views" / "000001.json").write_text(json.dumps(t))
    p = run("verify", bad)
    assert p.returncode == 1
    assert "view 1: the truth names the image '000001.png'" in p.stdout and "'000001.jpg'" in p.stdout


@pytest.mark.blender
def test_the_truth_records_the_sensor_and_the_quality_and_is_otherwise_the_plain_one(noisy, plain):
    sc = scene_file.load(Path(noisy).parent / "noisy.json")
    for v, (t, t0) in enumerate(zip(truths(noisy), truths(plain))):
        assert t["image"] == f"{v:06d}.jpg" and t["jpeg_quality"] == QUALITY
        assert t["sensor"] == sensor.record(sc.sensor, v)
        assert t["sensor"]["seed"] == 3 and t["sensor"]["view"] == v and t["sensor"]["bit_depth"] == 12
        rest = {k: x for k, x in t.items() if k not in ("sensor", "jpeg_quality", "image")}
        assert rest == {k: x for k, x in t0.items() if k != "image"}     # the geometric truth is unchanged
        assert t0["image"] == f"{v:06d}.png" and "sensor" not in t0 and "jpeg_quality" not in t0


@pytest.mark.blender
def test_each_view_is_the_jpeg_of_the_sensors_image_of_its_render(noisy, plain):
    """The plain dataset's PNG is the same render (same poses, same pixels); through the
    sensor for its view, made 8-bit and encoded at QUALITY it is the noisy view's file."""
    sc = scene_file.load(Path(noisy).parent / "noisy.json")
    for v in range(VIEWS):
        render = cv2.imread(str(plain / "views" / f"{v:06d}.png"), cv2.IMREAD_UNCHANGED)
        assert render.dtype == np.uint16 and render.max() > 60000
        img8 = sensor.to_8bit(sensor.apply(render, sc.sensor, v))
        ok, want = cv2.imencode(".jpg", img8, [cv2.IMWRITE_JPEG_QUALITY, QUALITY])
        assert ok and (noisy / "views" / f"{v:06d}.jpg").read_bytes() == want.tobytes(), v
        ok, ideal = cv2.imencode(".jpg", sensor.to_8bit(render), [cv2.IMWRITE_JPEG_QUALITY, QUALITY])
        assert want.tobytes() != ideal.tobytes()                    # the noise is in it


@pytest.mark.blender
def test_the_detections_are_of_the_decoded_jpeg(noisy, plain):
    from dltlab.check.observe import detect_targets
    from dltlab.detect import read_image
    from dltlab.vocabulary import eop_from_values

    sc = scene_file.load(Path(noisy).parent / "noisy.json")
    for v, t in enumerate(truths(noisy)):
        img = read_image(noisy / "views" / t["image"])
        assert img.dtype == np.float32 and img.shape == (240, 320)
        det, _ = detect_targets(replace(sc, eop=eop_from_values(t["eop"])), img)
        stored = json.loads((noisy / "views" / f"{v:06d}.det.json").read_text())["detections"]
        assert [d["id"] for d in stored] == [int(i) for i in det.ids] and len(stored) >= 20
        np.testing.assert_allclose([[d["u"], d["v"]] for d in stored], det.uv, atol=1e-9)
        ideal = json.loads((plain / "views" / f"{v:06d}.det.json").read_text())["detections"]
        assert stored != ideal                                      # not the noiseless image's


@pytest.mark.blender
def test_colmap_and_opencv_exports_name_the_jpeg(noisy, plain):
    for folder, suffix in ((noisy, ".jpg"), (plain, ".png")):
        lines = [ln for ln in (folder / "colmap" / "images.txt").read_text().splitlines() if ln and ln[0] != "#"]
        names = [ln.split()[9] for ln in lines if len(ln.split()) == 10]
        assert names == [f"{v:06d}{suffix}" for v in range(VIEWS)]
        for v in range(VIEWS):
            fs = cv2.FileStorage(str(folder / "opencv" / f"{v:06d}.yml"), cv2.FILE_STORAGE_READ)
            node = fs.getNode("image")
            if suffix == ".jpg":
                assert node.string() == f"{v:06d}.jpg"
            else:                       # a PNG dataset's file stays what it was: no such key
                assert node.isNone()
            fs.release()


@pytest.mark.blender
def test_a_resume_finds_the_jpeg_views_complete(noisy, tmp_path):
    again = tmp_path / "again"
    shutil.copytree(noisy, again)
    scene = Path(noisy).parent / "noisy.json"
    p = run("--scene", scene, "--views", VIEWS, "--out", again, "--seed", 4, "--jpeg-quality", QUALITY, "--resume")
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.startswith(f"{VIEWS} of {VIEWS} views present (0 rendered now"), p.stdout
    # another quality is another dataset
    p = run("--scene", scene, "--views", VIEWS, "--out", again, "--seed", 4, "--jpeg-quality", 80, "--resume")
    assert p.returncode == 2 and "holds another dataset" in p.stderr


@pytest.mark.blender
def test_an_8bit_sensor_writes_8bit_pngs_that_verify(plain, tmp_path_factory):
    s8 = {"full_well_e": 10000, "read_noise_e": 3, "bit_depth": 8}
    out = _dataset(tmp_path_factory, "eight", s8)
    assert run("verify", out).returncode == 0
    sc = scene_file.load(Path(out).parent / "eight.json")
    assert sc.sensor == {**s8, "seed": 0}                           # the seed defaults to 0
    for v, t in enumerate(truths(out)):
        img = cv2.imread(str(out / "views" / t["image"]), cv2.IMREAD_UNCHANGED)
        assert t["image"] == f"{v:06d}.png" and "jpeg_quality" not in t and img.dtype == np.uint8
        render = cv2.imread(str(plain / "views" / f"{v:06d}.png"), cv2.IMREAD_UNCHANGED)
        assert np.array_equal(img, sensor.apply(render, sc.sensor, v))


@pytest.mark.parametrize("q", [0, 101])
def test_a_bad_jpeg_quality_exits_2_with_one_line(q, tmp_path):
    p = run("--scene", SMALL, "--views", 2, "--out", tmp_path / "ds", "--jpeg-quality", q)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert "--jpeg-quality" in lines[0] and f"got {q}" in lines[0]
    assert not (tmp_path / "ds").exists()


def test_the_quality_is_a_setting_only_when_given():
    from dltlab.dataset.config import settings

    _, cfg = settings(SMALL, 2, "random", 0, 6, {})
    assert "jpeg_quality" not in cfg
    _, cfg = settings(SMALL, 2, "random", 0, 6, {}, jpeg_quality=75)
    assert cfg["jpeg_quality"] == 75
