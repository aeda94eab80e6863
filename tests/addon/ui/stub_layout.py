"""A stand-in for ``bpy.types.UILayout`` that records what a panel draws (headless bpy
has no window to draw in). No project import: Blender-side tests use it."""

from __future__ import annotations


class _OperatorProperties:
    """What ``layout.operator`` returns: the operator's properties, set by the panel."""


class StubLayout:
    """Records labels, operators, props and templates; nested layouts share the log."""

    def __init__(self, log=None):
        self.log = [] if log is None else log
        self.alert = False

    def label(self, text="", icon="NONE", **_):
        self.log.append(("label", text, icon))

    def operator(self, idname, text="", icon="NONE", **_):
        self.log.append(("operator", idname, text))
        return _OperatorProperties()

    def prop(self, data, name, **_):
        assert hasattr(data, name), name
        self.log.append(("prop", name))

    def prop_search(self, data, name, *_args, **_):
        self.prop(data, name)

    def template_list(self, list_type, _list_id, data, collection, *_args, **_):
        assert hasattr(data, collection), collection
        self.log.append(("template_list", list_type, collection))

    def template_curve_mapping(self, data, name, **_):
        assert getattr(data, name) is not None
        self.log.append(("template_curve_mapping", name))

    def row(self, **_):
        return StubLayout(self.log)

    column = box = grid_flow = row


def draw(bpy, panel_name: str):
    """Run a registered panel's ``draw`` on a stub layout; returns the log."""
    layout = StubLayout()
    panel = getattr(bpy.types, panel_name)
    panel.draw(type("Panel", (), {"layout": layout})(), bpy.context)
    return layout.log
