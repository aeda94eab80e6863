"""Measures of how well a take was retargeted, for the tests and the benches.

- :mod:`.metrics`: contact errors, cross-performer spread, foot slide, the lowest foot
  point, turning drift and elbow/knee flips of a retargeted take (metres, radians).

Not shipped: ``blender_manifest.toml`` leaves ``/quality/`` out of the extension, so
nothing the extension ships may import it, and it imports no Blender module
(``tests/quality/test_metrics.py`` holds both).
"""
