"""Retargeting core: numpy only (never bpy, mathutils or bmesh).

Units: metres, seconds, radians. Quaternions are (w, x, y, z). Blender axes: right-handed,
Z up, the character faces -Y (its left is +X). Every function is vectorised over frames,
so the same call solves one live frame or a whole take.
"""
