"""``dltlab dataset``: ground truth, exports read by real clients, determinism across
workers, shards and a SIGKILL mid-run, ``verify``, bad input."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"
DLTLAB = str(Path(sys.executable).with_name("dltlab"))


def run(*args, timeout=600):
    return subprocess.run([DLTLAB, "dataset", *map(str, args)], capture_output=True, text=True, timeout=timeout)


def truth_bytes(folder, n):
    return [(Path(folder) / "views" / f"{v:06d}.json").read_bytes() for v in range(n)]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / "ref"
    p = run("--scene", SMALL, "--views", 6, "--out", out, "--seed", 7)
    assert p.returncode == 0, p.stderr[-2000:]
    return out


def test_dataset_layout_and_verify(reference):
    assert (reference / "manifest.json").exists()
    m = json.loads((reference / "manifest.json").read_text())
    assert m["views"] == 6 and m["seed"] == 7 and "bpy" in m["versions"]
    assert all(len(d) == 64 for d in m["files"].values()) and "views/000005.png" in m["files"]
    t = json.loads((reference / "views" / "000000.json").read_text())
    assert {"iop", "eop", "dlt", "opencv", "blender", "targets", "redraws"} <= set(t)
    assert len(t["dlt"]) == 11 and np.array(t["opencv"]["K"]).shape == (3, 3)
    det = json.loads((reference / "views" / "000000.det.json").read_text())
    assert len(det["detections"]) >= 6
    p = run("verify", reference)
    assert p.returncode == 0 and "OK" in p.stdout


def test_colmap_export_reprojects_with_pycolmap(reference):
    pycolmap = pytest.importorskip("pycolmap")
    r = pycolmap.Reconstruction()
    r.read_text(str(reference / "colmap"))
    assert r.num_images() == 6 and r.num_points3D() == 24
    worst = 0.0
    for im in r.images.values():
        t = json.loads((reference / "views" / im.name.replace(".png", ".json")).read_text())
        for g in t["targets"]:
            if g["visible"]:
                xy = im.project_point(r.points3D[g["id"] + 1].xyz)
                worst = max(worst, abs(xy[0] - 0.5 - g["u"]), abs(xy[1] - 0.5 - g["v"]))
    assert worst < 1e-6


def test_colmap_has_one_shared_camera_and_bop_is_k_r_t(reference):
    cams = [ln.split() for ln in (reference / "colmap" / "cameras.txt").read_text().splitlines()
            if not ln.startswith("#")]
    assert len(cams) == 1 and cams[0][:2] == ["1", "PINHOLE"]
    imgs = [ln.split() for ln in (reference / "colmap" / "images.txt").read_text().splitlines()
            if not ln.startswith("#")][::2]
    assert [i[8] for i in imgs] == ["1"] * 6
    bop = json.loads((reference / "bop" / "scene_camera.json").read_text())
    assert sorted(bop) == [str(v) for v in range(6)] and not (reference / "bop" / "distorted.txt").exists()
    for v in range(6):
        t = json.loads((reference / "views" / f"{v:06d}.json").read_text())
        c = bop[str(v)]
        K, R = np.reshape(c["cam_K"], (3, 3)), np.reshape(c["cam_R_w2c"], (3, 3))
        g = [g for g in t["targets"] if g["visible"]]
        h = (np.array([[x["X"], x["Y"], x["Z"]] for x in g]) @ R.T + c["cam_t_w2c"]) @ K.T
        assert np.abs(h[:, :2] / h[:, 2:] - [[x["u"], x["v"]] for x in g]).max() < 1e-6


def test_opencv_yaml_matches_the_ground_truth(reference):
    import cv2

    t = json.loads((reference / "views" / "000002.json").read_text())
    fs = cv2.FileStorage(str(reference / "opencv" / "000002.yml"), cv2.FILE_STORAGE_READ)
    np.testing.assert_allclose(fs.getNode("camera_matrix").mat(), t["opencv"]["K"], rtol=1e-15)
    np.testing.assert_allclose(fs.getNode("R").mat(), t["opencv"]["R"], rtol=1e-15)
    np.testing.assert_array_equal(fs.getNode("distortion_coefficients").mat(), np.zeros((1, 5)))
    fs.release()


def test_calibrate_camera_recovers_K_within_its_uncertainty(reference):
    import cv2

    obj, img = [], []
    t0 = json.loads((reference / "views" / "000000.json").read_text())
    for v in range(6):
        det = json.loads((reference / "views" / f"{v:06d}.det.json").read_text())
        t = json.loads((reference / "views" / f"{v:06d}.json").read_text())
        XYZ = {g["id"]: (g["X"], g["Y"], g["Z"]) for g in t["targets"]}
        obj.append(np.array([XYZ[d["id"]] for d in det["detections"]], np.float32))
        img.append(np.array([(d["u"], d["v"]) for d in det["detections"]], np.float32))
    K_true = np.array(t0["opencv"]["K"])
    K0 = K_true.copy()
    K0[0, 0] *= 1.02
    K0[1, 1] *= 0.98
    K0[:2, 2] += 5.0
    flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2
             | cv2.CALIB_FIX_K3)
    rms, K, dist, _, _, std_in, _, _ = cv2.calibrateCameraExtended(
        obj, img, (t0["opencv"]["width"], t0["opencv"]["height"]), K0, np.zeros(5), flags=flags)
    assert rms < 0.05
    est = [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]
    true = [K_true[0, 0], K_true[1, 1], K_true[0, 2], K_true[1, 2]]
    sd = std_in.ravel()[:4]
    assert np.all(sd > 0)
    assert np.all(np.abs(np.array(est) - true) <= 4 * sd), (est, true, sd)


def test_score_of_the_dataset_own_files_and_detections(reference, tmp_path):
    """``dltlab score`` on a rendered dataset: its own COLMAP export (cameras.txt, images.txt,
    written from what Blender read back) scores perfect, and dltlab's own detections of the
    renders (views/*.det.json) score as the check measures them: every disc matched, none
    wrong, sub-0.1 px."""
    views = [json.loads((reference / "views" / f"{v:06d}.json").read_text()) for v in range(6)]
    lines = ["image,id,u,v"]
    for v in views:
        det = json.loads((reference / "views" / v["image"].replace(".png", ".det.json")).read_text())
        lines += [f"{v['image']},{d['id']},{d['u']!r},{d['v']!r}" for d in det["detections"]]
    (tmp_path / "det.csv").write_text("\n".join(lines) + "\n")
    p = subprocess.run([DLTLAB, "score", str(reference), "--detections", str(tmp_path / "det.csv"),
                        "--calibration", str(reference / "colmap" / "cameras.txt"),
                        "--poses", str(reference / "colmap" / "images.txt"), "--json", "--max-rms", "0.1"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and p.stderr == "", p.stderr
    s = json.loads(p.stdout)
    d = s["detections"]
    visible = sum(g["visible"] for v in views for g in v["targets"])
    assert d["wrong"] == 0 and d["matched"] + d["missed"] + d["hidden"] + d["cut"] == visible
    assert d["matched"] >= 0.9 * visible and d["rms_px"] < 0.1
    c = s["calibration"]["projection"]
    assert c["max_frame_px"] < 1e-9 and s["poses"]["rotation_deg"]["max"] < 1e-9
    assert s["poses"]["position"]["max"] < 1e-9


def test_same_ground_truth_with_two_workers_and_with_shards(reference, tmp_path):
    p = run("--scene", SMALL, "--views", 6, "--out", tmp_path / "w2", "--seed", 7, "--workers", 2)
    assert p.returncode == 0, p.stderr[-2000:]
    assert truth_bytes(tmp_path / "w2", 6) == truth_bytes(reference, 6)
    for shard in ("1/2", "0/2"):
        p = run("--scene", SMALL, "--views", 6, "--out", tmp_path / "sh", "--seed", 7, "--shard", shard)
        assert p.returncode == 0, p.stderr[-2000:]
        if shard == "1/2":
            assert not (tmp_path / "sh" / "manifest.json").exists()
            assert sorted(x.name for x in (tmp_path / "sh" / "views").glob("*.json") if ".det" not in x.name) == \
                ["000001.json", "000003.json", "000005.json"]
    assert truth_bytes(tmp_path / "sh", 6) == truth_bytes(reference, 6)
    assert run("verify", tmp_path / "sh").returncode == 0


def test_sigkill_mid_render_then_resume_gives_the_same_dataset(reference, tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([DLTLAB, "dataset", "--scene", str(SMALL), "--views", "6", "--out", str(out),
                             "--seed", "7"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not (out / "views" / "000001.json").exists():
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "manifest.json").exists()
    assert run("verify", out).returncode == 1          # incomplete: no manifest
    p = run("--scene", SMALL, "--views", 6, "--out", out, "--seed", 7, "--resume")
    assert p.returncode == 0, p.stderr[-2000:]
    assert truth_bytes(out, 6) == truth_bytes(reference, 6)
    assert run("verify", out).returncode == 0


def test_verify_reports_corrupt_missing_and_inconsistent_views(reference, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(reference, bad)
    png = bad / "views" / "000001.png"
    png.write_bytes(png.read_bytes()[:-10] + b"0123456789")
    (bad / "views" / "000002.det.json").unlink()
    t = json.loads((bad / "views" / "000003.json").read_text())
    t["targets"][0]["u"] += 0.01
    (bad / "views" / "000003.json").write_text(json.dumps(t))
    p = run("verify", bad)
    assert p.returncode == 1
    assert "corrupt (checksum): views/000001.png" in p.stdout
    assert "missing: views/000002.det.json" in p.stdout
    assert "view 3: stored projections disagree" in p.stdout


@pytest.mark.parametrize("args,words", [
    (["--views", 0], "--views must be a positive integer"),
    (["--views", 3, "--shard", "3/2"], "--shard must be I/N with 0 <= I < N"),
    (["--views", 3, "--shard", "x"], "--shard must be I/N"),
    (["--views", 3, "--box", -1], "--box must be a finite number >= 0"),
    (["--views", 3, "--poses", "strip", "--overlap", 1.5], "overlaps must be in [0, 1)"),
    (["--views", 3, "--min-visible", 3], "--min-visible must be >= 6"),
    (["--views", 3, "--workers", 0], "--workers must be >= 1"),
])
def test_bad_input_one_line_exit_2(tmp_path, args, words):
    p = run("--scene", SMALL, "--out", tmp_path / "o", *args)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in p.stderr


def test_folder_holding_another_dataset_is_refused(reference):
    p = run("--scene", SMALL, "--views", 6, "--out", reference, "--seed", 8)
    assert p.returncode == 2 and "holds another dataset" in p.stderr
    p = run("--scene", SMALL, "--views", 6, "--out", reference, "--seed", 7)
    assert p.returncode == 2 and "--resume" in p.stderr


def test_dask_local_cluster_with_two_workers_gives_the_same_dataset(reference, tmp_path):
    pytest.importorskip("distributed")
    p = run("--scene", SMALL, "--views", 6, "--out", tmp_path / "dask", "--seed", 7, "--workers", 2,
            "--scheduler", "local")
    assert p.returncode == 0, p.stderr[-2000:]
    assert truth_bytes(tmp_path / "dask", 6) == truth_bytes(reference, 6)
    assert run("verify", tmp_path / "dask").returncode == 0


def test_unreachable_scheduler_is_one_line(tmp_path):
    p = run("--scene", SMALL, "--views", 2, "--out", tmp_path / "o", "--scheduler", "tcp://127.0.0.1:9")
    assert p.returncode == 3 and "cannot reach the Dask scheduler" in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
