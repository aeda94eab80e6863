"""The render node's program outputs that need no ``bpy``: what a rendered frame (a numpy
``(H, W, 4)`` uint8 RGBA array, straight alpha, top row first) is sent out through once
Blender has made it.

- :mod:`.control`: the control channel: the operator's session publishes what changes
  the picture (tables, profiles, delays, lens, method, target), every node applies it.
- :mod:`.ndi`: NDI output with alpha (:class:`~.ndi.NdiSender`), through the optional
  extra ``lucy-live[ndi]`` (``ndi-python``, which bundles the NDI runtime). The library is
  imported only when a sender is made, so importing this package never needs it, and
  the Blender extension does not bundle it.

Nothing here imports Blender; the control channel stands on ``addon/core`` and
``addon/live`` (the forms of what it carries), NDI on ``common/`` alone.
"""
