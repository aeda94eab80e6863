"""Procedural, deterministic character rigs. ``lucy_proportions`` and ``lucy_layout`` are
plain data and numpy; ``build_lucy`` turns them into Blender scene data."""
