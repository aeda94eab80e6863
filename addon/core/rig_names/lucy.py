"""Lucy's own rig (``rigs/lucy_layout.py``): the role names are her bone names."""

from typing import Final

from ..character import OPTIONAL_ROLES, REQUIRED_ROLES
from . import RigNames

NAMES: Final = RigNames(
    kind="lucy",
    description="Lucy Live's own rig (lucy build-rig)",
    source="rigs/lucy_layout.py",
    bones={role: (role,) for role in REQUIRED_ROLES + OPTIONAL_ROLES},
)
