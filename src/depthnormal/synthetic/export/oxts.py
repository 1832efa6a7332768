"""OXTS (GPS/IMU) files and timestamps of a KITTI raw drive, computed from the camera path.

``oxts/data/<%010d>.txt`` holds KITTI's 30 values per frame (:data:`OXTS_FIELDS`: lat,
lon, alt, roll, pitch, yaw, velocities, accelerations, angular rates, accuracies and
modes); frames are 10 Hz apart, velocities backward differences of the camera centers.

Conventions:
    Vehicle axes: forward = camera z, left = -camera x, up = -camera y. KITTI's yaw is 0
    facing east and counter-clockwise; the scenes' world +z is north and their yaw
    turns clockwise, so ``yaw_kitti = pi / 2 - yaw``; KITTI's pitch is positive front
    down, the scenes' positive looking up.
"""

from __future__ import annotations

import math
from datetime import datetime, timedelta

import numpy as np

#: The 30 OXTS fields in file order.
OXTS_FIELDS: tuple[str, ...] = (
    "lat",
    "lon",
    "alt",
    "roll",
    "pitch",
    "yaw",
    "vn",
    "ve",
    "vf",
    "vl",
    "vu",
    "ax",
    "ay",
    "az",
    "af",
    "al",
    "au",
    "wx",
    "wy",
    "wz",
    "wf",
    "wl",
    "wu",
    "pos_accuracy",
    "vel_accuracy",
    "navstat",
    "numsats",
    "posmode",
    "velmode",
    "orimode",
)

_START = datetime(2011, 9, 26, 13, 2, 25, 964389)
_LAT0, _LON0, _ALT0 = 49.011212804408, 8.4228850417969, 112.83492279053
_EARTH = 6378137.0


def _timestamps(count: int) -> str:
    lines = []
    for i in range(count):
        t = _START + timedelta(microseconds=100_000 * i)
        lines.append(t.strftime("%Y-%m-%d %H:%M:%S.") + f"{t.microsecond:06d}" + "000")
    return "\n".join(lines) + "\n"


def _oxts(centers: np.ndarray, R_wc: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """``(T, 30)`` OXTS rows from camera centers, camera-to-world rotations and ``(yaw, pitch, roll)``.

    Velocities are backward differences at 10 Hz (frame 0: forward difference),
    accelerations and angular rates backward differences of those (frame 0: zero).
    """
    count = len(centers)
    rate = 10.0
    velocity = np.zeros_like(centers)
    accel = np.zeros_like(centers)
    turn = np.zeros_like(angles)
    if count > 1:
        velocity[1:] = (centers[1:] - centers[:-1]) * rate
        velocity[0] = (centers[1] - centers[0]) * rate
        accel[1:] = (velocity[1:] - velocity[:-1]) * rate
        turn[1:] = (angles[1:] - angles[:-1]) * rate
    # Vehicle axes in the world: forward = camera z, left = -camera x, up = -camera y.
    forward, left, up = R_wc[:, :, 2], -R_wc[:, :, 0], -R_wc[:, :, 1]
    rows = np.zeros((count, 30))
    north, east, height = centers[:, 2], centers[:, 0], -centers[:, 1]
    rows[:, 0] = _LAT0 + np.degrees(north / _EARTH)
    rows[:, 1] = _LON0 + np.degrees(east / (_EARTH * math.cos(math.radians(_LAT0))))
    rows[:, 2] = _ALT0 + height
    yaw, pitch, roll = angles[:, 0], angles[:, 1], angles[:, 2]
    rows[:, 3] = roll
    rows[:, 4] = -pitch  # KITTI: positive = front down; ours: positive = looking up
    rows[:, 5] = math.pi / 2 - yaw  # KITTI: 0 = east, counter-clockwise; ours: 0 = north (+z), clockwise
    rows[:, 6], rows[:, 7] = velocity[:, 2], velocity[:, 0]  # vn, ve
    for k, axis in enumerate((forward, left, up)):
        rows[:, 8 + k] = (velocity * axis).sum(-1)  # vf, vl, vu
        rows[:, 11 + k] = rows[:, 14 + k] = (accel * axis).sum(-1)  # ax, ay, az and af, al, au
    rates = np.stack([turn[:, 2], -turn[:, 1], -turn[:, 0]], axis=-1)  # about forward, left, up
    rows[:, 17:20] = rates  # wx, wy, wz
    rows[:, 20:23] = rates  # wf, wl, wu
    rows[:, 23], rows[:, 24] = 0.05, 0.02  # pos_accuracy, vel_accuracy
    rows[:, 25:30] = (4, 10, 4, 4, 6)  # navstat, numsats, posmode, velmode, orimode
    return rows


def _format_oxts(row: np.ndarray) -> str:
    floats = " ".join(repr(float(v)) for v in row[:25])
    ints = " ".join(str(int(v)) for v in row[25:])
    return f"{floats} {ints}\n"
