"""The Lucy Live bridge: a plain Python program (pyserial, numpy) that speaks the studio's
device protocols, assembles frames, streams them to Blender over UDP and records takes.
It never imports bpy."""
