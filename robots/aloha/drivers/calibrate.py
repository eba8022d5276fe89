"""Calibrating a Dynamixel ALOHA: homing offsets from the arms resting in a known pose.

With every servo's torque off and its homing offset 0, each reads its raw position; the
offset that makes it read the pose's joint angle is written to the servo and to the
calibration file, and read back. Drive modes (shadows reversed) are set first, since the
offset applies after the direction. Gripper ends are kept from an earlier file.
"""

from __future__ import annotations

import numpy as np

from robots.aloha.driver import DriverError
from robots.aloha.drivers import control_table as ct
from robots.aloha.drivers.arm import Arm
from robots.aloha.drivers.calibration import ArmCalibration


def calibrate_arm(arm: Arm, pose: np.ndarray) -> ArmCalibration:
    """Offsets that make `arm` (resting in `pose`, 7 joints in rad) read `pose`."""
    b = arm.bus
    b.open()
    arm.torque(False)
    offsets, modes = {}, {}
    for k, joint in enumerate(arm.layout.joints):
        for i in (joint.id, joint.shadow):
            if i is None:
                continue
            modes[i] = arm.cal.drive_mode(arm.layout, i)
            b.write(ct.DRIVE_MODE, i, modes[i])
            b.write(ct.HOMING_OFFSET, i, 0)
            offsets[i] = ct.ticks(pose[k]) - b.read(ct.PRESENT_POSITION, i)
            b.write(ct.HOMING_OFFSET, i, offsets[i])
            got = b.read(ct.PRESENT_POSITION, i)
            if abs(got - ct.ticks(pose[k])) > 2:
                raise DriverError(f"{arm.name}: id {i} reads {got} after calibration, "
                                  f"expected {ct.ticks(pose[k])}: is the arm at rest?")
    return ArmCalibration(homing_offsets=offsets, drive_modes=modes, gripper=arm.cal.gripper)
