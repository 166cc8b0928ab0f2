"""Machine frames of a setup and the rotary positions of a 3+2 machine.

A setup puts the part on the table with its orientation u (a unit vector in the part's frame)
pointing up, machine +Z. Its frame maps part coordinates to machine coordinates: p' = R p + t, with
R the smallest rotation taking u to +Z and t placing the part's lowest point on the table (Z = 0)
and its bounding box centred on the table's axis (X = Y = 0).

A table-tilting A/C machine ("xyzac-trt" in LinuxCNC: C turns the table about Z, A tilts it about X)
keeps its spindle along +Z and turns the part instead. With C applied first and then A, the tool
axis it machines along, in the setup frame, is v = (sin A sin C, sin A cos C, cos A): A is the
tilt from vertical (0 to 90 degrees for a downward cutter) and C the azimuth.
"""

from __future__ import annotations

import numpy as np

from ..choices import KINEMATICS
from ..errors import InputError


def rotation_to_z(u) -> np.ndarray:
    """The smallest rotation matrix taking unit vector u to +Z (about X by 180 degrees for -Z)."""
    u = np.asarray(u, dtype=np.float64)
    norm = np.linalg.norm(u)
    if not norm > 0:
        raise InputError("an orientation has no length", None, "give a nonzero up direction")
    u = u / norm
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(u, z)
    s, c = np.linalg.norm(axis), float(u @ z)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def setup_frame(up, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of the setup with the part's `up` pointing up (see the module doc)."""
    R = rotation_to_z(up)
    placed = vertices @ R.T
    lo, hi = placed.min(axis=0), placed.max(axis=0)
    t = -np.array([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2]])
    return R, t


def ac_angles(axis_in_setup) -> tuple[float, float]:
    """(A, C) in degrees for a tool axis given in the setup frame (tip to spindle)."""
    v = np.asarray(axis_in_setup, dtype=np.float64)
    v = v / np.linalg.norm(v)
    a = float(np.degrees(np.arccos(np.clip(v[2], -1.0, 1.0))))
    c = float(np.degrees(np.arctan2(v[0], v[1]))) if np.hypot(v[0], v[1]) > 1e-12 else 0.0
    return a, c


def axis_from_ac(a_deg: float, c_deg: float) -> np.ndarray:
    """The tool axis in the setup frame of table positions (A, C), degrees."""
    a, c = np.radians(a_deg), np.radians(c_deg)
    return np.array([np.sin(a) * np.sin(c), np.sin(a) * np.cos(c), np.cos(a)])


def rotary_matrix(a_deg: float, c_deg: float) -> np.ndarray:
    """Rx(A) Rz(C): where a table-tilting A/C machine puts a fixture point when at (A, C)."""
    a, c = np.radians(a_deg), np.radians(c_deg)
    rz = np.array([[np.cos(c), -np.sin(c), 0.0], [np.sin(c), np.cos(c), 0.0], [0.0, 0.0, 1.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), -np.sin(a)], [0.0, np.sin(a), np.cos(a)]])
    return rx @ rz


def program_frame(rotation, translation, a_deg: float, c_deg: float, kinematics: str,
                  vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(M, b, fixture rotation, fixture translation) for one patch: programmed points are
    M m + b for model points m, and the tool axis is +Z.
    xyzac-trt: the setup's fixture, then the table at (A, C): M = Rx(A) Rz(C) R, b = Rx Rz t.
    3-axis: a fixture of its own, turned so the tool axis is +Z (M = Rx(A) Rz(C) R, the same
    turn), its lowest point on the table and centred (as setup_frame)."""
    kinematics = KINEMATICS.key(kinematics)
    rotation, translation = np.asarray(rotation, float), np.asarray(translation, float)
    turn = rotary_matrix(a_deg, c_deg)
    if kinematics == "xyzac-trt":
        return turn @ rotation, turn @ translation, rotation, translation
    M = turn @ rotation
    placed = vertices @ M.T
    lo, hi = placed.min(axis=0), placed.max(axis=0)
    b = -np.array([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2]])
    return M, b, M, b
