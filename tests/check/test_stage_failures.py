"""A valid scene never exits 2: whatever a stage of the check raises once the scene has
validated (InputError included, which used to escape as "bad input") is a failed check,
exit 1, with a report that names the stage, the render and the overlay kept, the traceback
in failure.txt and none of it on stderr. One pipeline function at a time is made to raise;
everything else is the real run through the real command."""

import json
from pathlib import Path

import numpy as np
import pytest

from dltlab.check.stages import StageFailed, stage
from dltlab.errors import InputError, SetupError

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"

# InputError is the worst case (it is what exited 2); LinAlgError is neither ours nor a ValueError
INJECTED = [pytest.param(InputError, id="InputError"), pytest.param(np.linalg.LinAlgError, id="LinAlgError")]


# -- stages.stage (pure)

def test_the_innermost_stage_names_the_failure():
    err = InputError("principal distances must be > 0")
    with pytest.raises(StageFailed) as info:
        with stage("estimation"):
            with stage("refinement"):
                raise err
    assert info.value.stage == "refinement" and info.value.exc is err and info.value.__cause__ is err
    assert str(info.value) == "the refinement stage failed: InputError: principal distances must be > 0"


def test_a_broken_environment_and_ctrl_c_pass_through_untouched():
    err = SetupError("Cycles' OSL tools are missing")
    with pytest.raises(SetupError) as info:
        with stage("detection"):
            raise err
    assert info.value is err
    with pytest.raises(KeyboardInterrupt):
        with stage("detection"):
            raise KeyboardInterrupt


def test_a_clean_stage_is_silent():
    ran = []
    with stage("DLT"):
        ran.append(True)
    assert ran == [True]


# -- the check through the command

def _scene(tmp_path, **camera):
    d = json.loads(SMALL.read_text())
    d["camera"].update(camera)
    f = tmp_path / "scene.json"
    f.write_text(json.dumps(d))
    return f


def _inject(monkeypatch, target, exc_type):
    """Make ``target`` raise ``exc_type``; returns the list its calls are counted in."""
    calls = []

    def fail(*args, **kwargs):
        calls.append(1)
        raise exc_type(f"injected into {target}")
    monkeypatch.setattr(target, fail)
    return calls


def _check(capfd, scene, out, *extra):
    from dltlab.cli import main

    capfd.readouterr()
    rc = main(["check", "--scene", str(scene), "--out", str(out), *extra])
    # capfd, not capsys: it sees what Blender's C code writes to the descriptors as well
    captured = capfd.readouterr()
    assert "Traceback" not in captured.err and "Exception ignored" not in captured.err, captured.err[-3000:]
    return rc, captured


def _assert_failed_in(out, captured, stage_name, exc_type, rendered=True, drawn=True):
    rep = json.loads((out / "report.json").read_text())
    assert rep["pass"] is False
    error = exc_type.__name__
    assert rep["failure"] == {**rep["failure"], "stage": stage_name, "error": error}
    assert rep["failure"]["message"].startswith("injected into ")
    assert rep["failures"] == [f"the {stage_name} stage failed: {error}: {rep['failure']['message']}"]
    assert f"  failed stage: {stage_name}: {error}: injected into " in captured.out
    assert f"Failed stage: {stage_name}: {error}: injected into " in (out / "report.md").read_text()
    tb = (out / "failure.txt").read_text()
    assert "Traceback (most recent call last)" in tb and f"{error}: injected into " in tb
    assert (out / "render.png").exists() == rendered
    assert (out / "overlay.png").exists() == (rendered and drawn)
    page = (out / "report.html").read_text()
    assert f"Failed stage: <b>{stage_name}</b>: {error}: injected into " in page and 'href="failure.txt"' in page
    assert ('src="overlay.png"' in page) == (rendered and drawn)
    assert not (out / "projection.png").exists() and 'src="projection.png"' not in page
    assert not list(out.glob(".dltlab-partial-*"))


@pytest.mark.blender
@pytest.mark.parametrize("exc_type", INJECTED)
@pytest.mark.parametrize("target, stage_name", [
    ("dltlab.detect.discs.correspond", "detection"),       # the name detect_discs calls
    ("dltlab.check.analysis.estimate_dlt", "DLT"),
    ("dltlab.check.analysis.refine", "refinement"),
])
def test_a_stage_that_raises_is_a_failed_check_not_bad_input(tmp_path, monkeypatch, capfd, target, stage_name,
                                                            exc_type):
    pytest.importorskip("bpy")
    calls = _inject(monkeypatch, target, exc_type)
    out = tmp_path / "out"
    rc, captured = _check(capfd, SMALL, out)
    assert calls, f"{target} was never called: the injection did not take effect"
    assert rc == 1, captured.err[-2000:]
    _assert_failed_in(out, captured, stage_name, exc_type)


@pytest.mark.blender
@pytest.mark.parametrize("exc_type", INJECTED)
def test_a_pose_fit_that_fails_falls_back_to_the_coarse_alignment(tmp_path, monkeypatch, capfd, exc_type):
    """The pose fit predicts a distorted camera's targets (the DLT refit has no lens). Where
    it fails on its matches (what a fit can fail with: InputError, LinAlgError) the
    predictions come from the coarse alignment of the approximate camera, the report's
    notes say so, and the check goes on to pass."""
    pytest.importorskip("bpy")
    calls = _inject(monkeypatch, "dltlab.check.observe.CameraModel._fit_pose", exc_type)
    out = tmp_path / "out"
    rc, captured = _check(capfd, _scene(tmp_path, distortion={"k1": -0.05}), out)
    assert calls, "the pose fit was never called: the injection did not take effect"
    assert rc == 0, captured.err[-2000:]
    rep = json.loads((out / "report.json").read_text())
    notes = rep["targets"]["notes"]
    assert any(n.startswith("the pose fit to") and f"failed ({exc_type.__name__}: injected" in n for n in notes)
    assert any("coarse alignment of the approximate camera" in n for n in notes)
    assert "Traceback" not in captured.err and not (out / "failure.txt").exists()


@pytest.mark.blender
def test_a_pose_fit_that_raises_a_bug_is_a_failed_detection(tmp_path, monkeypatch, capfd):
    """Anything else a fit raises is a bug of ours, not a fit that failed: the detection
    stage fails (exit 1, failure.txt), never exit 2."""
    pytest.importorskip("bpy")
    calls = _inject(monkeypatch, "dltlab.check.observe.CameraModel._fit_pose", TypeError)
    out = tmp_path / "out"
    rc, captured = _check(capfd, _scene(tmp_path, distortion={"k1": -0.05}), out)
    assert calls and rc == 1, captured.err[-2000:]
    _assert_failed_in(out, captured, "detection", TypeError)


@pytest.mark.blender
@pytest.mark.parametrize("reader,args", [("read_image", ("--full-frame",)), ("as_float", ())],
                         ids=["full-frame", "regions"])
def test_a_render_that_cannot_be_read_back_is_kept(tmp_path, monkeypatch, capfd, reader, args):
    """The reader's InputError on the check's own render (the PNG read back, or the region
    path's composite taken from memory): a detection failure, not bad input; the render is
    kept, and with no image there is no overlay."""
    pytest.importorskip("bpy")
    calls = _inject(monkeypatch, f"dltlab.check.loop.{reader}", InputError)
    out = tmp_path / "out"
    rc, captured = _check(capfd, SMALL, out, *args)
    assert calls and rc == 1, captured.err[-2000:]
    _assert_failed_in(out, captured, "detection", InputError, drawn=False)


@pytest.mark.blender
def test_without_a_render_the_failure_is_still_reported(tmp_path, monkeypatch, capfd):
    """--noise-free: the true projections, no render and so no overlay; the rest as above."""
    pytest.importorskip("bpy")
    calls = _inject(monkeypatch, "dltlab.check.analysis.estimate_dlt", InputError)
    out = tmp_path / "out"
    rc, captured = _check(capfd, SMALL, out, "--noise-free")
    assert calls and rc == 1, captured.err[-2000:]
    _assert_failed_in(out, captured, "DLT", InputError, rendered=False)


@pytest.mark.blender
def test_an_overlay_that_fails_leaves_the_report_and_a_later_pass_drops_failure_txt(tmp_path, monkeypatch,
                                                                                    capfd):
    """The report stage's overlay raising: the failure report is written without it. The
    next run into the same folder passes and removes the earlier failure.txt, which would
    otherwise read as its own."""
    pytest.importorskip("bpy")
    calls = _inject(monkeypatch, "dltlab.check.overlay.overlay", InputError)
    out = tmp_path / "out"
    rc, captured = _check(capfd, SMALL, out)
    assert calls and rc == 1, captured.err[-2000:]
    rep = json.loads((out / "report.json").read_text())
    assert rep["failure"]["stage"] == "report" and rep["failure"]["error"] == "InputError"
    assert (out / "render.png").exists() and not (out / "overlay.png").exists()
    assert (out / "failure.txt").exists()
    monkeypatch.undo()
    rc, captured = _check(capfd, SMALL, out)
    assert rc == 0, captured.out[-2000:]
    assert "failure" not in json.loads((out / "report.json").read_text())
    assert not (out / "failure.txt").exists() and (out / "overlay.png").exists()
    assert (out / "projection.png").exists() and "Failed stage" not in (out / "report.html").read_text()


@pytest.mark.blender
@pytest.mark.parametrize("target", ["dltlab.figures.projection_figure", "dltlab.check.html_report.page"])
def test_a_figure_or_page_that_fails_is_a_failed_report_stage(tmp_path, monkeypatch, capfd, target):
    """projection.png or report.html raising: a failed report stage, its report written
    without them; report.html then is the last-resort page where the page module is what
    fails. A stale projection.png of an earlier run is removed."""
    pytest.importorskip("bpy")
    out = tmp_path / "out"
    out.mkdir()
    (out / "projection.png").write_bytes(b"an earlier run's")
    calls = _inject(monkeypatch, target, InputError)
    rc, captured = _check(capfd, SMALL, out)
    assert calls and rc == 1, captured.err[-2000:]
    rep = json.loads((out / "report.json").read_text())
    assert rep["failure"]["stage"] == "report" and rep["failure"]["message"] == f"injected into {target}"
    assert not (out / "projection.png").exists() and (out / "failure.txt").exists()
    page = (out / "report.html").read_text()
    assert f"injected into {target}" in page
    assert ("Failed stage: <b>report</b>" in page) == target.endswith("projection_figure")
