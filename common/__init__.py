"""The layer below both programs: what the bridge and the add-on must agree on.

- :mod:`.body`: the body vocabulary (attention points, segments, strain channels,
  landmarks, the performer-profile format, the sensor-samples type);
- :mod:`.wire`: the wire format, one UDP datagram per frame (``docs/wire-format.md``);
- :mod:`.take`: the take file, crash-safe recordings of those datagrams
  (``docs/take-format.md``);
- :mod:`.sequence`: exact accounting of the wire's 32-bit sequence numbers;
- :mod:`.rotation_floats`: rotations on plain Python floats, one record at a time;
- :mod:`.rotation_arrays`: the same rotations on numpy arrays, vectorised over frames.

Plain Python and numpy only. It imports neither the bridge nor the add-on, nor Blender
(``tests/test_layering.py`` holds that); both of them import it.
"""
