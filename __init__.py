"""Lucy Live: Blender requires this file beside blender_manifest.toml.

It only hands over to :mod:`addon.registration`. The import is deferred so that the
numpy-only core (``addon.core``) and the rig data can be imported without Blender.
"""


def register() -> None:
    from .addon import registration

    registration.register()


def unregister() -> None:
    from .addon import registration

    registration.unregister()
