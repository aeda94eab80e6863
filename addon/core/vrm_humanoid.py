"""The humanoid bones a VRM file names for itself, as a :class:`.bone_map.BoneMap`.

A VRM model carries its own bone map: VRM 0.x in ``extensions.VRM.humanoid.humanBones``
(a list of ``{"bone": "leftUpperLeg", "node": 12}``), VRM 1.0 in
``extensions.VRMC_vrm.humanoid.humanBones`` (an object ``{"leftUpperLeg": {"node": 12}}``).
Each names a glTF node by index; the node's ``name`` is the bone's name after import.
:func:`bone_map_from_gltf` turns either into a map of kind ``"vrm-metadata"``;
:func:`read_gltf_json` reads the JSON of a ``.vrm``/``.glb`` (the binary container's first
chunk, bounded: the mesh and texture chunk is never read) or a ``.gltf``. Every failure
is a :class:`VrmMetadataError` naming the file and the field.

VRM 0.x counts the thumb Proximal, Intermediate, Distal; VRM 1.0 Metacarpal, Proximal,
Distal: the same three bones, so each version's names map to ``thumb.01`` .. ``thumb.03``.
The core's ``chest`` is where the arms hang: ``upperChest`` where the file names one.
"""

from __future__ import annotations

import json
import os
import stat
import struct
from collections.abc import Mapping
from pathlib import Path
from typing import Final

from .bone_map import BoneMap, BoneMapError

KIND: Final = "vrm-metadata"
MAX_JSON_CHUNK_BYTES: Final = 64 << 20
"""The largest glTF JSON read (64 MiB): a real model's JSON is well under a megabyte; its
meshes and textures live in the binary chunk, which is never read."""
_GLB_MAGIC: Final = b"glTF"
_JSON_CHUNK: Final = b"JSON"

_FINGERS_1: Final = {
    "Thumb": ("Metacarpal", "Proximal", "Distal"),
    "Index": ("Proximal", "Intermediate", "Distal"),
    "Middle": ("Proximal", "Intermediate", "Distal"),
    "Ring": ("Proximal", "Intermediate", "Distal"),
    "Little": ("Proximal", "Intermediate", "Distal"),
}
_FINGER_ROLES: Final = {
    "Thumb": "thumb",
    "Index": "f_index",
    "Middle": "f_middle",
    "Ring": "f_ring",
    "Little": "f_pinky",
}
_LIMBS: Final = {
    "Shoulder": "shoulder",
    "UpperArm": "upper_arm",
    "LowerArm": "forearm",
    "Hand": "hand",
    "UpperLeg": "thigh",
    "LowerLeg": "shin",
    "Foot": "foot",
    "Toes": "toe",
}
_CENTRE: Final = {"hips": "hips", "spine": "spine", "neck": "neck", "head": "head", "jaw": "jaw"}


class VrmMetadataError(BoneMapError):
    """VRM humanoid metadata that cannot be read; the message names the file and field."""


def humanoid_roles(version: int) -> dict[str, str]:
    """VRM humanoid bone name (``leftUpperArm``) -> core role (``upper_arm.L``), for VRM
    ``version`` 0 (0.x) or 1 (1.0). ``chest`` and ``upperChest`` are left to
    :func:`bone_map_from_humanoid` (the arms hang from the higher one)."""
    out = dict(_CENTRE)
    for side, word in (("L", "left"), ("R", "right")):
        for limb, role in _LIMBS.items():
            out[f"{word}{limb}"] = f"{role}.{side}"
        for finger, joints in _FINGERS_1.items():
            if version == 0 and finger == "Thumb":
                joints = ("Proximal", "Intermediate", "Distal")
            for k, joint in enumerate(joints):
                out[f"{word}{finger}{joint}"] = f"{_FINGER_ROLES[finger]}.{k + 1:02d}.{side}"
    return out


def bone_map_from_humanoid(humanoid: Mapping[str, str], version: int) -> BoneMap:
    """A :class:`BoneMap` from VRM humanoid bone name -> bone name (see :func:`humanoid_roles`);
    names the core has no role for (eyes, ``chest`` below an ``upperChest``) are left out."""
    roles = humanoid_roles(version)
    bones: dict[str, str] = {}
    for vrm_name, bone in humanoid.items():
        role = roles.get(vrm_name)
        if role is not None:
            bones[role] = bone
    chest = humanoid.get("upperChest") or humanoid.get("chest")
    if chest:
        bones["chest"] = chest
    return BoneMap(bones, KIND)


def humanoid_from_gltf(gltf: object, source: str = "glTF") -> tuple[dict[str, str], int]:
    """(VRM humanoid bone name -> node name, VRM version 0 or 1) from a glTF JSON object.

    Raises :class:`VrmMetadataError` naming ``source`` and the field when the object has
    no VRM humanoid, or a bone names a node that is not there or has no name."""
    if not isinstance(gltf, dict):
        raise VrmMetadataError(f"{source}: expected a glTF JSON object, got {type(gltf).__name__}")
    extensions = gltf.get("extensions")
    extensions = extensions if isinstance(extensions, dict) else {}
    if "VRMC_vrm" in extensions:
        version, where = 1, "extensions.VRMC_vrm.humanoid.humanBones"
        human = _field(extensions["VRMC_vrm"], ("humanoid", "humanBones"), source, where)
        if not isinstance(human, dict):
            raise VrmMetadataError(f"{source}: field '{where}': expected an object, got {human!r}")
        pairs = [
            (name, _get(entry, "node"), f"{where}.{name}.node") for name, entry in human.items()
        ]
    elif "VRM" in extensions:
        version, where = 0, "extensions.VRM.humanoid.humanBones"
        human = _field(extensions["VRM"], ("humanoid", "humanBones"), source, where)
        if not isinstance(human, list):
            raise VrmMetadataError(f"{source}: field '{where}': expected a list, got {human!r}")
        pairs = []
        for i, entry in enumerate(human):
            name = _get(entry, "bone")
            if not isinstance(name, str) or not name:
                raise VrmMetadataError(
                    f"{source}: field '{where}[{i}].bone': expected a humanoid bone name, "
                    f"got {name!r}"
                )
            pairs.append((name, _get(entry, "node"), f"{where}[{i}].node"))
    else:
        raise VrmMetadataError(
            f"{source}: no VRM humanoid (field 'extensions.VRMC_vrm' for VRM 1.0 or "
            "'extensions.VRM' for VRM 0.x); not a VRM model"
        )
    nodes = gltf.get("nodes")
    if not isinstance(nodes, list):
        raise VrmMetadataError(f"{source}: field 'nodes': expected a list of glTF nodes")
    out: dict[str, str] = {}
    for name, node, field_name in pairs:
        if isinstance(node, bool) or not isinstance(node, int) or not 0 <= node < len(nodes):
            raise VrmMetadataError(
                f"{source}: field '{field_name}': expected a node index 0..{len(nodes) - 1}, "
                f"got {node!r}"
            )
        node_name = _get(nodes[node], "name")
        if not isinstance(node_name, str) or not node_name:
            raise VrmMetadataError(
                f"{source}: field 'nodes[{node}].name' (humanoid bone {name!r}): "
                f"expected the bone's name, got {node_name!r}"
            )
        out[name] = node_name
    return out, version


def bone_map_from_gltf(gltf: object, source: str = "glTF") -> BoneMap:
    """The bone map a VRM model's glTF JSON names (kind ``"vrm-metadata"``)."""
    humanoid, version = humanoid_from_gltf(gltf, source)
    try:
        return bone_map_from_humanoid(humanoid, version)
    except BoneMapError as error:
        raise VrmMetadataError(f"{source}: {error}") from None


def bone_map_from_file(path: str | Path) -> BoneMap:
    """The bone map a ``.vrm``, ``.glb`` or ``.gltf`` file names for itself."""
    return bone_map_from_gltf(read_gltf_json(path), str(path))


GLTF_SUFFIXES: Final = (".vrm", ".glb", ".gltf")


def load_bone_map(path: str | Path) -> BoneMap:
    """A bone map from ``path``: the VRM humanoid of a ``.vrm``/``.glb``/``.gltf`` (where
    a model imported by Blender's glTF importer keeps it: the importer drops the file's
    extensions), else a Lucy bone-map preset (:meth:`BoneMap.load`)."""
    if Path(path).suffix.lower() in GLTF_SUFFIXES:
        return bone_map_from_file(path)
    return BoneMap.load(path)


# --------------------------------------------------------------------------------------
def _get(entry: object, key: str) -> object:
    return entry.get(key) if isinstance(entry, dict) else None


def _field(data: object, keys: tuple[str, ...], source: str, where: str) -> object:
    for key in keys:
        if not isinstance(data, dict) or key not in data:
            raise VrmMetadataError(f"{source}: field '{where}' is missing")
        data = data[key]
    return data


def read_gltf_json(path: str | Path, max_bytes: int = MAX_JSON_CHUNK_BYTES) -> object:
    """The JSON of a glTF file: the first chunk of a binary ``.vrm``/``.glb`` (only its
    header and that chunk are read), or the whole of a text ``.gltf``. A regular file
    only; raises :class:`VrmMetadataError` naming the file and what is wrong."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as error:
        raise VrmMetadataError(f"{path}: cannot read the VRM/glTF file: {error.strerror}") from None
    with os.fdopen(fd, "rb") as file:
        status = os.fstat(file.fileno())
        if not stat.S_ISREG(status.st_mode):
            raise VrmMetadataError(f"{path}: not a regular file; expected a .vrm, .glb or .gltf")
        start = file.read(20)
        if start[:4] == _GLB_MAGIC:
            text = _glb_json(file, start, status.st_size, str(path), max_bytes)
        else:
            if status.st_size > max_bytes:
                raise VrmMetadataError(
                    f"{path}: {status.st_size} bytes of glTF JSON; at most {max_bytes} are read"
                )
            text = start + file.read(max_bytes)
    try:
        return json.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as error:
        raise VrmMetadataError(
            f"{path}: the glTF JSON is not JSON ({type(error).__name__}); expected a .vrm, "
            ".glb or .gltf file"
        ) from None


def _glb_json(file, start: bytes, size: int, source: str, max_bytes: int) -> bytes:
    """The JSON chunk of a binary glTF whose first 20 bytes are ``start``."""
    if len(start) < 20:
        raise VrmMetadataError(f"{source}: {len(start)} bytes: too short for a binary glTF header")
    version, length, chunk_length = struct.unpack_from("<III", start, 4)
    chunk_type = start[16:20]
    if version != 2:
        raise VrmMetadataError(f"{source}: binary glTF version {version}; expected 2")
    if chunk_type != _JSON_CHUNK:
        raise VrmMetadataError(
            f"{source}: first chunk type {chunk_type!r}; expected {_JSON_CHUNK!r} (glTF 2.0)"
        )
    if length > size or 20 + chunk_length > min(length, size):
        raise VrmMetadataError(
            f"{source}: the header says {length} bytes and a JSON chunk of {chunk_length}, "
            f"the file has {size}: truncated"
        )
    if chunk_length > max_bytes:
        raise VrmMetadataError(
            f"{source}: JSON chunk of {chunk_length} bytes; at most {max_bytes} are read"
        )
    return file.read(chunk_length)
