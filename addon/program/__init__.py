"""The render node's program outputs that need no ``bpy``: what a rendered frame (a numpy
``(H, W, 4)`` uint8 RGBA array, straight alpha, top row first) is sent out through once
Blender has made it.

- :mod:`.ndi`: NDI output with alpha (:class:`~.ndi.NdiSender`), through the optional
  extra ``lucy-live[ndi]`` (``ndi-python``, which bundles the NDI runtime). The library is
  imported only when a sender is made, so importing this package never needs it, and
  the Blender extension does not bundle it.

Each output module imports nothing from Blender, and nothing above ``common/`` but its
own package.
"""
