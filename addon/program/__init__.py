"""The render node's pieces that need no bpy (run beside or under Blender)."""
