"""The add-on's panels, headless: every panel's draw() runs against a layout stand-in that
checks each call against the real RNA (a property the data does not have, an operator id
that is not registered, a keyword or icon UILayout does not take: all fail the test), and
records what was drawn, so the tests can say which rows a panel shows and when."""

import json
from types import SimpleNamespace

import pytest

bpy = pytest.importorskip("bpy")
pytestmark = pytest.mark.blender

from dltlab import ui  # noqa: E402
from dltlab.blender import camera as blender_camera  # noqa: E402
from dltlab.ui import panels  # noqa: E402

_UILAYOUT = bpy.types.UILayout.bl_rna.functions


def registered_operator(idname):
    """True when ``idname`` ("module.name") names a registered operator. ``hasattr(bpy.ops.m, n)``
    is no test: bpy.ops makes a wrapper for any name on demand; only the wrapper's RNA type
    lookup fails (KeyError) for an operator that is not registered."""
    module, dot, name = idname.partition(".")
    if not (dot and module and name) or "." in name:
        return False
    try:
        getattr(getattr(bpy.ops, module), name).get_rna_type()
    except (KeyError, AttributeError):
        return False
    return True


class LayoutStandIn:
    """What the panels call of ``bpy.types.UILayout``, in pure Python. Every call is checked
    against the real UILayout function (keyword names, icon names) and its own target (the RNA
    of the data for prop(), the registered operators for operator()); a failed check raises
    AssertionError. Calls are recorded in drawing order: ``items`` holds this layout's own,
    ``calls`` (shared with all sub-layouts) the whole panel's, as (kind, name) pairs."""

    def __init__(self, kind="layout", calls=None):
        self.kind = kind
        self.calls = [] if calls is None else calls
        self.items = []
        self.kwargs = {}

    def _check(self, method, kwargs):
        params = {p.identifier: p for p in _UILAYOUT[method].parameters if not p.is_output}
        for key, value in kwargs.items():
            assert key in params, f"UILayout.{method}() takes no keyword {key!r}"
            if key == "icon":
                assert value in params["icon"].enum_items, f"UILayout.{method}(): no icon {value!r}"

    def _record(self, kind, name, kwargs, child=None):
        entry = SimpleNamespace(kind=kind, name=name, kwargs=kwargs, layout=child)
        self.items.append(entry)
        self.calls.append((kind, name))
        return entry

    def _sub(self, kind, kwargs):
        self._check(kind, kwargs)
        child = LayoutStandIn(kind, self.calls)
        child.kwargs = kwargs
        self._record(kind, None, kwargs, child)
        return child

    def column(self, **kwargs):
        return self._sub("column", kwargs)

    def row(self, **kwargs):
        return self._sub("row", kwargs)

    def box(self, **kwargs):
        return self._sub("box", kwargs)

    def grid_flow(self, **kwargs):
        return self._sub("grid_flow", kwargs)

    def prop(self, data, property, **kwargs):
        self._check("prop", kwargs)
        rna = getattr(data, "bl_rna", None)
        assert rna is not None, f"prop({data!r}, {property!r}): the data is no RNA struct"
        assert property in rna.properties, \
            f"prop(): {rna.identifier} has no property {property!r} (it has {sorted(rna.properties.keys())})"
        self._record("prop", property, kwargs)

    def operator(self, operator, **kwargs):
        self._check("operator", kwargs)
        assert registered_operator(operator), f"operator(): {operator!r} is no registered operator"
        self._record("operator", operator, kwargs)
        return SimpleNamespace()  # the operator's properties (none set by the panels)

    def label(self, **kwargs):
        self._check("label", kwargs)
        text = kwargs.get("text", "")
        assert isinstance(text, str), f"label(): text {text!r} is no string"
        self._record("label", text, kwargs)

    def __getattr__(self, name):  # only for names not defined above
        if name.startswith("__"):
            raise AttributeError(name)
        if name in _UILAYOUT or name in bpy.types.UILayout.bl_rna.properties:
            raise AssertionError(f"UILayout.{name} is real but the stand-in lacks it: add it here")
        raise AssertionError(f"UILayout has no {name!r}")

    def find(self, kind):
        """The sub-layouts of ``kind`` made directly in this layout."""
        return [e.layout for e in self.items if e.kind == kind]

    def names(self, kind):
        return [e.name for e in self.items if e.kind == kind]


@pytest.fixture
def context(scene):
    cam = blender_camera.new_camera(scene)
    bpy.context.view_layer.objects.active = cam
    return SimpleNamespace(scene=scene, active_object=cam)


def draw(panel, context):
    """Run ``panel.draw`` (Panel instances cannot be made by hand) on a fresh stand-in."""
    fake = SimpleNamespace(layout=LayoutStandIn())
    panel.draw(fake, context)
    return fake.layout


REPORT = {
    "pass": True,
    "detection_rms_px": 0.01234,
    "parameters": {
        "cx": {"truth": 50.0, "recovered": 50.0001, "error": 1e-4, "sigma": 2e-4},
        "omega": {"truth": 0.1, "recovered": 0.1000002, "error": 2e-7, "sigma": 5e-7},
    },
}


# the stand-in itself: it must fail, or the panel tests pass vacuously

def test_stand_in_fails_on_a_property_the_rna_does_not_have(context):
    layout = LayoutStandIn()
    layout.prop(context.scene.dltlab, "seed")                         # the controls: these exist
    layout.prop(context.active_object.dltlab, "omega")
    with pytest.raises(AssertionError, match="no_such_property"):
        layout.prop(context.scene.dltlab, "no_such_property")
    with pytest.raises(AssertionError, match="target_kind"):            # a scene property, not a camera's
        layout.prop(context.active_object.dltlab, "target_kind")
    with pytest.raises(AssertionError, match="no RNA struct"):
        layout.prop(SimpleNamespace(seed=0), "seed")
    assert layout.calls == [("prop", "seed"), ("prop", "omega")]


def test_stand_in_fails_on_an_operator_id_that_is_not_registered():
    layout = LayoutStandIn()
    layout.operator("dltlab.check")
    layout.operator("wm.read_factory_settings")
    for bad in ("dltlab.no_such_operator", "no_such_module.check", "dltlab", "dltlab.", ".check",
                "dltlab.check.more", "DLTLAB_OT_check"):
        with pytest.raises(AssertionError, match="no registered operator"):
            layout.operator(bad)
    assert layout.calls == [("operator", "dltlab.check"), ("operator", "wm.read_factory_settings")]


def test_stand_in_fails_on_a_keyword_icon_or_method_uilayout_does_not_have(context):
    layout = LayoutStandIn()
    with pytest.raises(AssertionError, match="no keyword 'colums'"):
        layout.grid_flow(colums=5)
    with pytest.raises(AssertionError, match="no icon 'NO_SUCH_ICON'"):
        layout.operator("dltlab.check", icon="NO_SUCH_ICON")
    with pytest.raises(AssertionError, match="no keyword 'txt'"):
        layout.prop(context.scene.dltlab, "seed", txt="Seed")
    with pytest.raises(AssertionError, match="no 'no_such_method'"):
        layout.no_such_method()
    with pytest.raises(AssertionError, match="stand-in lacks it"):
        layout.separator()
    assert layout.calls == []


def test_stand_in_records_sub_layouts_in_drawing_order():
    layout = LayoutStandIn()
    col = layout.column(align=True)
    col.label(text="a")
    box = layout.box()
    grid = box.grid_flow(columns=2, even_columns=True, align=True)
    grid.label(text="b", icon="ERROR")
    assert layout.calls == [("column", None), ("label", "a"), ("box", None), ("grid_flow", None), ("label", "b")]
    assert layout.find("column") == [col] and layout.find("box") == [box] and box.find("grid_flow") == [grid]
    assert grid.kwargs == {"columns": 2, "even_columns": True, "align": True} and grid.names("label") == ["b"]


# the panels

@pytest.mark.parametrize("panel", ui.PANELS, ids=lambda p: p.__name__)
def test_every_panel_polls_and_draws_with_a_camera_selected(panel, context):
    assert panel in ui.classes
    poll = getattr(panel, "poll", None)
    if poll is not None:
        assert poll(context) is True
    layout = draw(panel, context)
    kinds = {kind for kind, _ in layout.calls}
    assert kinds & {"prop", "operator"}, f"{panel.__name__} drew nothing: {layout.calls}"


def test_camera_panels_hide_without_a_camera(scene):
    empty = bpy.data.objects.new("not a camera", None)
    scene.collection.objects.link(empty)
    for panel in (panels.DLTLAB_PT_interior, panels.DLTLAB_PT_exterior):
        for obj in (None, empty):
            assert not panel.poll(SimpleNamespace(scene=scene, active_object=obj)), (panel.__name__, obj)


def test_main_panel_draws_the_scene_file_buttons(context):
    layout = draw(panels.DLTLAB_PT_main, context)
    assert layout.calls == [("column", None), ("operator", "dltlab.load_scene"), ("operator", "dltlab.save_scene")]


def test_camera_panels_draw_every_orientation_field(context):
    layout = draw(panels.DLTLAB_PT_interior, context)
    assert layout.find("column")[0].names("prop") == list(panels.CAMERA_IOP_FIELDS)
    layout = draw(panels.DLTLAB_PT_exterior, context)
    assert layout.find("column")[0].names("prop") == [*panels.CAMERA_EOP_FIELDS, "origin"]
    assert layout.find("row")[0].names("operator") == ["dltlab.apply_orientation", "dltlab.read_orientation"]


def test_dictionary_is_drawn_only_for_aruco_targets(context):
    s = context.scene.dltlab
    assert s.target_kind == "disc"
    layout = draw(panels.DLTLAB_PT_targets, context)
    assert layout.find("column")[0].names("prop") == list(panels.TARGET_FIELDS)
    assert ("prop", "dictionary") not in layout.calls
    assert layout.names("operator") == ["dltlab.create_targets"]
    s.target_kind = "aruco"
    layout = draw(panels.DLTLAB_PT_targets, context)
    assert layout.find("column")[0].names("prop") == [*panels.TARGET_FIELDS, "dictionary"]
    assert layout.names("operator") == ["dltlab.create_targets"]


def test_check_panel_without_a_report_draws_no_table(context):
    assert context.scene.dltlab.report_json == ""
    layout = draw(panels.DLTLAB_PT_check, context)
    assert layout.calls == [("prop", "output_dir"), ("operator", "dltlab.check")]


@pytest.mark.parametrize("passed", [True, False], ids=["pass", "fail"])
def test_check_panel_draws_the_report_table(context, passed):
    context.scene.dltlab.report_json = json.dumps({**REPORT, "pass": passed})
    layout = draw(panels.DLTLAB_PT_check, context)
    assert layout.names("prop") == ["output_dir"] and layout.names("operator") == ["dltlab.check"]
    [box] = layout.find("box")
    [verdict] = [e for e in box.items if e.kind == "label"]
    assert verdict.name == ("PASS" if passed else "FAIL") + "   detection RMS 0.0123 px"
    assert verdict.kwargs["icon"] == ("CHECKMARK" if passed else "ERROR")
    [grid] = box.find("grid_flow")
    assert grid.kwargs["columns"] == 5
    assert grid.names("label") == ["parameter", "truth", "recovered", "error", "sigma",
                                   "cx", "50", "50.0001", "1.00e-04", "2.00e-04",
                                   "omega", "0.1", "0.1", "2.00e-07", "5.00e-07"]
    assert box.names("operator") == ["dltlab.show_overlay"]
    assert layout.calls[-1] == ("operator", "dltlab.show_overlay")


def test_check_panel_names_the_failed_stage(context):
    """A report whose stage raised has no detection RMS and no table: the verdict and the
    stage that failed."""
    rep = {"pass": False, "failures": ["the refinement stage failed: InputError: injected"], "parameters": {},
           "failure": {"stage": "refinement", "error": "InputError", "message": "injected"}}
    context.scene.dltlab.report_json = json.dumps(rep)
    layout = draw(panels.DLTLAB_PT_check, context)
    [box] = layout.find("box")
    assert [e.name for e in box.items if e.kind == "label"] == ["FAIL", "refinement failed: InputError: injected"]
    assert box.names("operator") == ["dltlab.show_overlay"]
