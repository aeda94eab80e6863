"""The one ordered list of Blender classes; registered in order, unregistered in reverse."""

from __future__ import annotations

import bpy

from .blender import live_session
from .ui import operators, panels, properties

CLASSES = (*properties.CLASSES, *operators.CLASSES, *panels.CLASSES)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    properties.register_properties()
    live_session.register_handlers()


def unregister() -> None:
    # A running live session holds sockets and threads: close and join them first. (The
    # module is imported up front: at exit the extension's files may be gone already.)
    live_session.stop_session()
    live_session.unregister_handlers()
    properties.unregister_properties()
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
