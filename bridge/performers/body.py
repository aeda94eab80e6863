"""A parametric human body for simulated performers: proportions, pose solving, sensors.

Proportions follow Winter's segment ratios (Biomechanics and Motor Control of Human
Movement, after Drillis & Contini 1966) scaled to any stature, with separate ratios for
arm length, leg length and shoulder width so that performers differ in shape, not only
in size. Units: metres; frames: the studio (Blender axes, Z up, facing -Y, left +X).

Segment poses are world positions of each segment's origin and world orientations
relative to the reference pose (standing, arms hanging, palms to the thighs), both
vectorised over frames. The same :func:`sensors_from_segments` and
:func:`landmarks_from_segments` serve the simulated and the BVH performers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...common import rotation_arrays as rot
from ...common.body import (
    BODY_POINTS,
    LANDMARKS,
    PROFILE_FORMAT,
    PROFILE_VERSION,
    SEGMENT_OF_POINT,
    anatomical_landmarks,
)
from .base import vec

# Reference-pose bone frames (Blender convention: local Y along the bone, Z its front).
_DOWN = np.array([0.0, 0.0, -1.0])
_FORWARD = np.array([0.0, -1.0, 0.0])


@dataclass(frozen=True)
class BodyDimensions:
    """One performer's body in the reference pose, metres (studio axes)."""

    height: float
    upper_arm: float
    forearm: float
    hand: float
    thigh: float
    shank: float
    ankle_height: float
    foot_length: float
    shoulder_half_width: float
    hip_half_spacing: float
    trunk: float  # waist point to neck base
    neck: float  # neck base to head point
    head: float  # head point to vertex

    @classmethod
    def from_height(
        cls, height: float, arm: float = 1.0, leg: float = 1.0, shoulders: float = 1.0
    ) -> BodyDimensions:
        """A body of stature ``height`` (m); ``arm``, ``leg`` and ``shoulders`` scale the
        arm segments, the leg segments and the shoulder width relative to Winter's average
        ratios (1.0 = average). The trunk absorbs the leg ratio so stature stays exact."""
        if not (0.5 < height < 2.6):
            raise ValueError(f"performer height must be 0.5..2.6 m, got {height}")
        for name, value in (("arm", arm), ("leg", leg), ("shoulders", shoulders)):
            if not (0.6 <= value <= 1.4):
                raise ValueError(f"limb ratio {name} must be 0.6..1.4, got {value}")
        h = height
        ankle = 0.039 * h
        shank = 0.246 * h * leg
        thigh = 0.245 * h * leg
        upper = h - (ankle + shank + thigh)
        # Trunk, neck and head share the upper body as in Winter (0.288 : 0.052 : 0.13).
        share = upper / (0.288 + 0.052 + 0.130)
        return cls(
            height=h,
            upper_arm=0.186 * h * arm,
            forearm=0.146 * h * arm,
            hand=0.108 * h,
            thigh=thigh,
            shank=shank,
            ankle_height=ankle,
            foot_length=0.152 * h,
            shoulder_half_width=0.129 * h * shoulders,
            hip_half_spacing=0.05 * h,
            trunk=0.288 * share,
            neck=0.052 * share,
            head=0.130 * share,
        )

    @property
    def waist_height(self) -> float:
        return self.ankle_height + self.shank + self.thigh

    @property
    def neck_base_height(self) -> float:
        return self.waist_height + self.trunk

    def offsets(self) -> dict[str, np.ndarray]:
        """Reference-pose offsets (see the profile schema in :mod:`.base`), metres."""
        h = self.height
        out = {}
        for side, sign in (("L", 1.0), ("R", -1.0)):
            out[f"shoulder.{side}"] = np.array([sign * self.shoulder_half_width, 0.01 * h, 0.0])
            out[f"hip.{side}"] = np.array([sign * self.hip_half_spacing, 0.0, 0.0])
            # Palm centre: a third of the hand down from the wrist, on the palm side.
            out[f"palm.{side}"] = np.array([-sign * 0.012 * h, 0.0, -0.33 * self.hand])
            out[f"heel.{side}"] = np.array([0.0, 0.25 * self.foot_length, -self.ankle_height])
            out[f"toe.{side}"] = np.array([0.0, -0.75 * self.foot_length, -self.ankle_height])
        out["head"] = np.array([0.0, -0.004 * h, self.neck])
        return out

    def landmark_offsets(self) -> dict[str, tuple[str, np.ndarray]]:
        """Landmark name -> (segment, offset from the segment origin), reference pose
        (the shared anatomical rule, :func:`body.anatomical_landmarks`)."""
        off = self.offsets()
        lm = anatomical_landmarks(
            self.height,
            head_top=np.array([0.0, 0.0, self.head]),
            shoulders={s: off[f"shoulder.{s}"] for s in "LR"},
            hips={s: off[f"hip.{s}"] for s in "LR"},
            palms={s: off[f"palm.{s}"] for s in "LR"},
            thigh=self.thigh,
            ankle_height=self.ankle_height,
            foot_length=self.foot_length,
        )
        assert set(lm) == set(LANDMARKS)
        return lm


def two_bone_positions(
    root: np.ndarray, target: np.ndarray, upper: float, lower: float, pole: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Middle joint and reached end of a two-bone limb (performer side, no softening).

    ``root``, ``target``, ``pole`` (..., 3): the limb bends towards ``pole`` (a direction).
    Targets out of reach are clamped to the straight limb. Metres.
    """
    delta = target - root
    dist = np.linalg.norm(delta, axis=-1, keepdims=True)
    axis = delta / np.maximum(dist, 1e-9)
    reach = np.clip(dist, abs(upper - lower) + 1e-6, upper + lower - 1e-9)
    along = (upper**2 + reach**2 - lower**2) / (2.0 * reach)
    height = np.sqrt(np.maximum(upper**2 - along**2, 0.0))
    bend = pole - np.sum(pole * axis, axis=-1, keepdims=True) * axis
    bend = rot.unit(bend)
    middle = root + axis * along + bend * height
    return middle, root + axis * reach


def bone_rotation(
    direction: np.ndarray, front: np.ndarray, rest_direction=_DOWN, rest_front=_FORWARD
) -> np.ndarray:
    """World rotation (w, x, y, z) taking a bone from its reference-pose frame (along
    ``rest_direction``, front ``rest_front``) to the frame along ``direction`` whose front
    is ``front`` made perpendicular."""
    current = rot.from_basis(direction, front)
    reference = rot.from_basis(np.broadcast_to(rest_direction, direction.shape), rest_front)
    return rot.multiply(current, rot.conjugate(reference))


def sensors_from_segments(
    origins: dict[str, np.ndarray],
    orientations: dict[str, np.ndarray],
    sensor_offsets: dict[str, dict],
) -> tuple[np.ndarray, np.ndarray]:
    """Exact (noise-free) sensor positions (N, 7, 3) and orientations (N, 7, 4).

    ``origins`` / ``orientations``: segment name -> (N, 3) / (N, 4) world values;
    ``sensor_offsets``: the profile's ``sensors`` entry.
    """
    positions, quats = [], []
    for point in BODY_POINTS:
        seg = SEGMENT_OF_POINT[point]
        q = orientations[seg]
        offset = np.asarray(sensor_offsets[point]["position_offset"], dtype=float)
        mount = np.asarray(sensor_offsets[point]["orientation_offset"], dtype=float)
        positions.append(origins[seg] + rot.rotate(q, offset))
        quats.append(rot.multiply(q, mount))
    return np.stack(positions, axis=1), rot.positive_w(np.stack(quats, axis=1))


def landmarks_from_segments(
    origins: dict[str, np.ndarray],
    orientations: dict[str, np.ndarray],
    landmark_offsets: dict[str, tuple[str, np.ndarray]],
) -> dict[str, np.ndarray]:
    """World landmark positions, name -> (N, 3) metres."""
    return {
        name: origins[seg] + rot.rotate(orientations[seg], np.asarray(offset))
        for name, (seg, offset) in landmark_offsets.items()
    }


def make_profile(
    *,
    name: str,
    source: str,
    dims: BodyDimensions,
    sensor_offsets: dict[str, dict],
    landmark_offsets: dict[str, tuple[str, np.ndarray]],
    offsets: dict[str, np.ndarray],
    strain_open: np.ndarray,
    strain_closed: np.ndarray,
    strain_channels: tuple[str, ...],
) -> dict:
    """Assemble a JSON-compatible performer profile (schema in :mod:`.base`)."""
    return {
        "format": PROFILE_FORMAT,
        "version": PROFILE_VERSION,
        "name": name,
        "source": source,
        "height": float(dims.height),
        "segments": {
            "upper_arm": float(dims.upper_arm),
            "forearm": float(dims.forearm),
            "thigh": float(dims.thigh),
            "shank": float(dims.shank),
            "ankle_height": float(dims.ankle_height),
            "foot_length": float(dims.foot_length),
        },
        "offsets": {key: vec(value) for key, value in offsets.items()},
        "reference": {
            "waist_height": float(dims.waist_height),
            "neck_base_height": float(dims.neck_base_height),
        },
        "sensors": {
            point: {
                "position_offset": vec(entry["position_offset"]),
                "orientation_offset": vec(entry["orientation_offset"]),
            }
            for point, entry in sensor_offsets.items()
        },
        "landmarks": {
            lm: {"segment": seg, "offset": vec(offset)}
            for lm, (seg, offset) in landmark_offsets.items()
        },
        "strain": {
            "channels": list(strain_channels),
            "open": vec(strain_open),
            "closed": vec(strain_closed),
        },
    }
