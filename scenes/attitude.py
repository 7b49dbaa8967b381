"""Frames and attitude: the one definition of every rotation used in the project.

World: local-level NED (x north, y east, z down). Body: x forward, y right wing, z down.
Camera: OpenCV (x right, y down, z along the optical axis).
Attitude is yaw psi, pitch theta, roll phi with ``R_wb = Rz(psi) Ry(theta) Rx(phi)``
(scipy: ``Rotation.from_euler("ZYX", [psi, theta, phi])``). Angles are radians in code
unless a name ends in ``_deg``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.core.errors import require_finite, require_range

WORLD_DOWN = np.array([0.0, 0.0, 1.0])
# NED world vectors to the z-up world the renderers and the sky share (x east, y north, z up).
ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
ENU_FROM_NED.flags.writeable = False

# Columns are the camera axes in body coordinates: camera x = body y (right wing),
# camera y = body z (down), camera z = body x (forward).
BODY_FROM_CAMERA_FORWARD = np.array(
    [
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
    ]
)


def rot_x(angle_rad: np.ndarray | float) -> np.ndarray:
    """Rotation matrix (..., 3, 3) about x by ``angle_rad`` (right-handed)."""
    a = np.asarray(angle_rad, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(angle_rad: np.ndarray | float) -> np.ndarray:
    """Rotation matrix (..., 3, 3) about y by ``angle_rad`` (right-handed)."""
    a = np.asarray(angle_rad, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(angle_rad: np.ndarray | float) -> np.ndarray:
    """Rotation matrix (..., 3, 3) about z by ``angle_rad`` (right-handed)."""
    a = np.asarray(angle_rad, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def ypr_matrix(yaw_rad, pitch_rad, roll_rad) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)``, broadcast over array inputs: shape (..., 3, 3)."""
    return rot_z(yaw_rad) @ rot_y(pitch_rad) @ rot_x(roll_rad)


def world_from_body(yaw_rad, pitch_rad, roll_rad) -> np.ndarray:
    """Body-to-world rotation ``R_wb`` for an aircraft attitude in radians."""
    return ypr_matrix(yaw_rad, pitch_rad, roll_rad)


def euler_from_matrix(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`ypr_matrix`: (yaw, pitch, roll) in radians, pitch in [-pi/2, pi/2]."""
    r = np.asarray(r, dtype=float)
    pitch = np.arcsin(np.clip(-r[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return yaw, pitch, roll


@dataclass(frozen=True)
class Attitude:
    """An aircraft attitude in degrees (yaw, pitch, roll as docs/design.md, "Conventions", defines them)."""

    yaw_deg: float
    pitch_deg: float
    roll_deg: float

    def __post_init__(self) -> None:
        for name in ("yaw_deg", "pitch_deg", "roll_deg"):
            object.__setattr__(self, name, require_finite(f"attitude.{name}", getattr(self, name)))

    def world_from_body(self) -> np.ndarray:
        """``R_wb`` (3, 3)."""
        return world_from_body(math.radians(self.yaw_deg), math.radians(self.pitch_deg), math.radians(self.roll_deg))


@dataclass(frozen=True)
class Mount:
    """How a camera sits on the airframe: yaw/pitch/roll in the body frame, degrees.

    The zero mount looks forward; ``R_bc = Rz(yaw) Ry(pitch) Rx(roll) R_bc0``.
    """

    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    roll_deg: float = 0.0

    def __post_init__(self) -> None:
        # A mount outside these ranges is a typo (400 deg) rather than a camera: refuse it.
        for name, limit in (("yaw_deg", 180.0), ("pitch_deg", 90.0), ("roll_deg", 180.0)):
            value = require_range(f"mount.{name}", getattr(self, name), -limit, limit, "deg")
            object.__setattr__(self, name, value)

    def body_from_camera(self) -> np.ndarray:
        """``R_bc`` (3, 3): camera-frame vectors to body-frame vectors (cached, read-only)."""
        return _body_from_camera(self)

    def to_dict(self) -> dict[str, float]:
        return {"yaw_deg": self.yaw_deg, "pitch_deg": self.pitch_deg, "roll_deg": self.roll_deg}


@functools.lru_cache(maxsize=256)
def _body_from_camera(mount: Mount) -> np.ndarray:
    m = ypr_matrix(math.radians(mount.yaw_deg), math.radians(mount.pitch_deg), math.radians(mount.roll_deg))
    r = m @ BODY_FROM_CAMERA_FORWARD
    r.setflags(write=False)
    return r


def down_in_body(pitch_rad: float, roll_rad: float) -> np.ndarray:
    """World down in body coordinates, ``R_wb^T e_z`` (the last row of ``R_wb``; yaw drops out)."""
    cp = math.cos(pitch_rad)
    return np.array([-math.sin(pitch_rad), cp * math.sin(roll_rad), cp * math.cos(roll_rad)])


def world_down_in_camera(r_wb: np.ndarray, r_bc: np.ndarray) -> np.ndarray:
    """World down (0, 0, 1) in camera coordinates, ``R_bc^T R_wb^T e_z``: shape (..., 3)."""
    r_cw = np.swapaxes(r_bc, -1, -2) @ np.swapaxes(r_wb, -1, -2)
    return r_cw[..., :, 2]


def camera_down(attitude: Attitude, mount: Mount) -> np.ndarray:
    """World down in the frame of a camera with ``mount`` on an aircraft at ``attitude``."""
    g_body = down_in_body(math.radians(attitude.pitch_deg), math.radians(attitude.roll_deg))
    return mount.body_from_camera().T @ g_body
