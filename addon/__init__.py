"""The Blender side of Lucy Live.

Layers, kept apart:

- ``core/``: numpy only, never imports bpy, mathutils or bmesh; vectorised over frames.
- ``blender/``: adapters that read and write scene data (rig build, render setup).
- ``ui/``: properties, operators and panels; thin, they call plain functions.
- ``registration``: the one ordered class list, registered by the root ``__init__``.

Nothing here imports bpy at package import time.
"""
