"""The add-on registered once per test module, and a fresh empty Blender scene per test."""

import pytest


@pytest.fixture(scope="module", autouse=True)
def registered():
    bpy = pytest.importorskip("bpy")
    import dltlab

    dltlab.register()
    yield bpy
    dltlab.unregister()


@pytest.fixture
def scene(registered):
    from dltlab.blender.render import stdout_to_stderr

    with stdout_to_stderr():
        registered.ops.wm.read_factory_settings(use_empty=True)
    return registered.context.scene
