"""`stack calibrate`: homing offsets of a Dynamixel ALOHA, with its arms resting in a pose.

The calibration file is the robot config's `real.driver_args.calibration`; afterwards the
driver opens the robot with it and checks every joint against the description's ranges.
"""

from __future__ import annotations

import argparse

import numpy as np

from robots.aloha.driver import DriverError
from stack.errors import UserError
from stack.setup.robots import load_robot_config

DYNAMIXEL = "robots.aloha.drivers.dynamixel:DynamixelAloha"


def calibrate_command(args: argparse.Namespace) -> int:
    from robots.aloha.drivers.calibrate import calibrate_arm
    from robots.aloha.drivers.calibration import save_calibration
    from robots.aloha.drivers.dynamixel import DynamixelAloha

    cfg = load_robot_config(args.robot, args.overrides).real
    path = cfg.driver_args.get("calibration", "")
    if cfg.driver != DYNAMIXEL or not path:
        raise UserError(f"robot {args.robot}: calibrate needs real.driver: {DYNAMIXEL} and "
                        "real.driver_args.calibration: PATH (where the file goes)")
    try:
        driver = DynamixelAloha(device=cfg.device, **cfg.driver_args)
        d = driver.description
        pose = d.to_native(d.home, "real")
        cals = {name: calibrate_arm(arm, pose[:7] if "left" in name else pose[7:])
                for name, arm in driver.arms.items()}
        driver.close()
        save_calibration(path, cals, note="arms resting in the description's home pose")
        check = DynamixelAloha(device=cfg.device, **cfg.driver_args)
        check.open()
        q = check.read_joints().positions
        check.close()
    except (DriverError, TypeError) as e:
        raise UserError(f"stack calibrate: {e}") from None
    print(f"calibration written to {path}: {len(cals)} arms; followers read (rad):")
    print(" ".join(f"{x:+.3f}" for x in np.round(q, 3)))
    return 0
