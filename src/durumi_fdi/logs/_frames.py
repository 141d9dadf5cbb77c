"""Frame conversions for the readers: ROS ENU/FLU -> NED/FRD, quaternions -> 3-2-1 Euler angles.

ROS (and so mavros) uses a world frame East-North-Up and a body frame Forward-Left-Up; aircraft
convention (and this package) uses North-East-Down and Forward-Right-Down. Between them the body y
and z axes flip (so q, r, and the y/z accelerations change sign), the world x/y swap and z flips
(so vertical speed changes sign and heading = 90 deg - ENU yaw).
"""

from __future__ import annotations

import numpy as np

#: ENU vector -> NED vector.
ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: FRD vector -> FLU vector (its own inverse).
FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])


def wrap_pi(angle: np.ndarray) -> np.ndarray:
    """Angle wrapped into [-pi, pi) [rad]."""
    return (np.asarray(angle, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def flu_to_frd(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body vector components FLU -> FRD."""
    return np.asarray(x, float), -np.asarray(y, float), -np.asarray(z, float)


def enu_to_ned(e: np.ndarray, n: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World vector components ENU -> NED (returns north, east, down)."""
    return np.asarray(n, float), np.asarray(e, float), -np.asarray(u, float)


def quat_to_dcm(w: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) body -> world of Hamilton unit quaternions (normalised here)."""
    q = np.stack([np.asarray(a, float) for a in (w, x, y, z)], axis=-1)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def dcm_to_euler(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw [rad] (3-2-1 sequence) of body -> world rotation matrices (n, 3, 3)."""
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    pitch = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return roll, pitch, yaw


def euler_ned_from_quat(w: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw [rad] of a body FRD -> NED quaternion (PX4 ``vehicle_attitude.q``)."""
    return dcm_to_euler(quat_to_dcm(w, x, y, z))


def euler_ned_from_enu_flu_quat(x: np.ndarray, y: np.ndarray, z: np.ndarray, w: np.ndarray
                                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw [rad] NED/FRD of a ROS body FLU -> world ENU quaternion (x, y, z, w order).

    Examples
    --------
    Level flight heading north: in ENU the nose points along +y, i.e. ENU yaw = +90 deg.

    >>> import numpy as np
    >>> s = np.sqrt(0.5)
    >>> [round(abs(float(a)), 6) for a in euler_ned_from_enu_flu_quat(0.0, 0.0, s, s)]
    [0.0, 0.0, 0.0]
    >>> round(float(np.degrees(euler_ned_from_enu_flu_quat(0.0, 0.0, 0.0, 1.0)[2])), 6)  # ENU yaw 0 = east
    90.0
    """
    r_enu_flu = quat_to_dcm(w, x, y, z)
    r_ned_frd = ENU_TO_NED @ r_enu_flu @ FRD_TO_FLU
    return dcm_to_euler(r_ned_frd)
