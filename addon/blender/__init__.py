"""Blender adapters: read and write scene data. They import bpy; the core never does."""
