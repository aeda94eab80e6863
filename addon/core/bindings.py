"""Which performer drives which character: the live session's bindings, and their preset
file (saved and loaded like a bone-map preset).

A studio with several performers streams them all on one bridge stream, each frame
tagged with a performer id (0..254, the bridge's cast order). A binding says "performer
N drives the armature named R"; a performer drives at most one rig and a rig follows at
most one performer. Plain Python: no numpy, no Blender.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from ...common.files import FileReadError, read_json_file

PRESET_FORMAT: Final = "lucy-performer-bindings"
PRESET_VERSION: Final = 1
MAX_PERFORMER: Final = 254  # wire v2: a u8 id, 255 kept back


class BindingError(ValueError):
    """A binding or a bindings preset that is not one (the message names the field)."""


@dataclass(frozen=True)
class PerformerBinding:
    """Performer id ``performer`` drives the armature object named ``rig``."""

    performer: int
    rig: str

    def __post_init__(self) -> None:
        if not isinstance(self.performer, int) or isinstance(self.performer, bool):
            raise BindingError(f"performer {self.performer!r}: expected an id from 0 to 254")
        if not 0 <= self.performer <= MAX_PERFORMER:
            raise BindingError(f"performer {self.performer}: expected an id from 0 to 254")
        if not isinstance(self.rig, str) or not self.rig:
            raise BindingError(f"performer {self.performer}: rig {self.rig!r}: expected a name")


def check_bindings(bindings: list[PerformerBinding]) -> list[PerformerBinding]:
    """``bindings`` ordered by performer; :class:`BindingError` when a performer or a rig
    is bound twice."""
    performers: dict[int, str] = {}
    rigs: dict[str, int] = {}
    for binding in bindings:
        if binding.performer in performers:
            raise BindingError(
                f"performer {binding.performer} is bound twice ({performers[binding.performer]!r}"
                f" and {binding.rig!r}): one rig per performer"
            )
        if binding.rig in rigs:
            raise BindingError(
                f"rig {binding.rig!r} is bound to performers {rigs[binding.rig]} and "
                f"{binding.performer}: one performer per rig"
            )
        performers[binding.performer] = binding.rig
        rigs[binding.rig] = binding.performer
    return sorted(bindings, key=lambda b: b.performer)


def bindings_to_dict(bindings: list[PerformerBinding]) -> dict:
    return {
        "format": PRESET_FORMAT,
        "version": PRESET_VERSION,
        "bindings": [
            {"performer": b.performer, "rig": b.rig} for b in check_bindings(list(bindings))
        ],
    }


def bindings_from_dict(data: object, source: str = "bindings") -> list[PerformerBinding]:
    """From :func:`bindings_to_dict`'s form; :class:`BindingError` naming ``source`` and
    the field."""
    if not isinstance(data, dict):
        raise BindingError(f"{source}: expected a JSON object, got {type(data).__name__}")
    for key, expected in (("format", PRESET_FORMAT), ("version", PRESET_VERSION)):
        if data.get(key) != expected:
            raise BindingError(
                f"{source}: field {key!r}: expected {expected!r}, got {data.get(key)!r}"
            )
    entries = data.get("bindings")
    if not isinstance(entries, list):
        raise BindingError(
            f"{source}: field 'bindings': expected a list of {{performer, rig}}, "
            f"got {type(entries).__name__}"
        )
    bindings = []
    for index, entry in enumerate(entries):
        where = f"{source}: bindings[{index}]"
        if not isinstance(entry, dict) or set(entry) != {"performer", "rig"}:
            raise BindingError(f"{where}: expected an object with performer and rig, got {entry!r}")
        try:
            bindings.append(PerformerBinding(entry["performer"], entry["rig"]))
        except BindingError as error:
            raise BindingError(f"{where}: {error}") from None
    try:
        return check_bindings(bindings)
    except BindingError as error:
        raise BindingError(f"{source}: {error}") from None


def save_bindings(bindings: list[PerformerBinding], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(bindings_to_dict(bindings), indent=2) + "\n", encoding="utf-8")
    return path


def load_bindings(path: str | Path) -> list[PerformerBinding]:
    """A bindings preset file; :class:`BindingError` naming the file and what is wrong."""
    path = Path(path)
    try:
        data = read_json_file(path, "bindings preset")
    except FileReadError as error:
        raise BindingError(str(error)) from None
    return bindings_from_dict(data, str(path))
