"""The Dynamixel driver against the emulated ALOHA, bytes on real pseudo-terminals."""

import time

import numpy as np
import pytest

from robots.aloha.description import load_description
from robots.aloha.driver import DriverError
from robots.aloha.drivers import control_table as ct
from robots.aloha.drivers.calibration import ArmCalibration, GripperEnds, save_calibration
from tests.robots.drivers.conftest import make_driver, settle

D = load_description()
HOME = D.to_native(D.home, "real")


def servo(emu, joint, side="left", shadow=False):
    return emu.servo(f"follower_{side}", joint, shadow)


def test_open_configures_every_servo_and_holds_where_the_arm_is(emu, driver):
    for side in ("left", "right"):
        bus = emu.buses[f"follower_{side}"]
        for sid, s in bus.servos.items():
            assert s.torque, f"{side} id {sid} torque"
            assert s.get(ct.GOAL_POSITION) == s.get(ct.PRESENT_POSITION)  # no jump
            assert s.get(ct.RETURN_DELAY_TIME) == 0
            assert s.get(ct.PROFILE_VELOCITY) > 0 and s.get(ct.PROFILE_ACCELERATION) > 0
            assert s.get(ct.BUS_WATCHDOG) == 0  # armed at the first command, not before
        grip = servo(emu, "gripper", side)
        assert grip.get(ct.OPERATING_MODE) == ct.CURRENT_BASED_POSITION_MODE
        assert grip.get(ct.CURRENT_LIMIT) == 300
        assert servo(emu, "elbow", side).get(ct.OPERATING_MODE) == ct.POSITION_MODE
        assert servo(emu, "shoulder", side, shadow=True).get(ct.DRIVE_MODE) & ct.DRIVE_REVERSE
    np.testing.assert_allclose(driver.read_joints().positions, HOME, atol=2 * ct.RAD_PER_TICK)


def test_one_sync_read_and_one_sync_write_per_bus_per_step(emu, driver):
    q = driver.read_joints().positions
    bus = emu.buses["follower_left"]
    driver.write_joints(q)  # arms the watchdog (one more packet)
    settle(driver)
    before = bus.stats.packets
    for _ in range(5):  # steps 2..6: no health check among them
        driver.read_joints()
        driver.write_joints(q)
    driver.read_joints()  # answered after the servos took the last write (one wire, in order)
    assert bus.stats.packets - before == 11


def test_commands_move_the_joints_and_shadows_follow_their_masters(emu, driver):
    q = driver.read_joints().positions.copy()
    q[[1, 2, 8]] += [0.2, -0.15, 0.1]  # left shoulder, left elbow, right shoulder
    driver.write_joints(q)
    settle(driver)
    pairs = (("left", "shoulder"), ("left", "elbow"), ("right", "shoulder"))
    for side, joint in pairs:  # in the same packet: they never pull apart
        master, shadow = servo(emu, joint, side), servo(emu, joint, side, shadow=True)
        assert master.get(ct.GOAL_POSITION) == shadow.get(ct.GOAL_POSITION)
    for _ in range(20):  # 0.4 s of control: the pair moves the joint together
        driver.write_joints(q)
        time.sleep(0.02)
    np.testing.assert_allclose(driver.read_joints().positions, q, atol=3 * ct.RAD_PER_TICK)
    for side, joint in pairs:
        master, shadow = servo(emu, joint, side), servo(emu, joint, side, shadow=True)
        assert shadow.shaft == pytest.approx(-master.shaft)  # mirrored on the joint
        assert master.hardware_error == shadow.hardware_error == 0  # no fight, no overload
    assert not emu.events


def test_a_bad_command_is_refused_whole_and_nothing_moves(emu, driver):
    q = driver.read_joints().positions.copy()
    goal = servo(emu, "waist").get(ct.GOAL_POSITION)
    for bad in (np.r_[q[:13], np.nan], np.r_[q[:4], 3.5, q[5:]], q[:7]):
        with pytest.raises(DriverError):
            driver.write_joints(bad)
    settle(driver)
    assert servo(emu, "waist").get(ct.GOAL_POSITION) == goal


def test_a_servo_of_another_model_is_refused_at_open(emu, tmp_path):
    from robots.aloha.drivers.layout import DEFAULT_FILE

    bad = tmp_path / "servos.yaml"
    bad.write_text(DEFAULT_FILE.read_text().replace(
        "waist: {id: 1, model: XM540-W270}", "waist: {id: 1, model: XM430-W350}", 1))
    with pytest.raises(DriverError, match=r"id 1 is model 1120 \(XM540-W270\).*XM430-W350"):
        make_driver(emu, servo_file=str(bad)).open()


def test_calibration_offsets_and_gripper_ends_map_onto_the_description(emu, tmp_path):
    # the left gripper's motor reads 0.2 .. 1.6 rad on this arm: its ends map to closed..open
    g = D.gripper("real")
    cal = {"follower_left": ArmCalibration(homing_offsets={1: 100},
                                           gripper=GripperEnds(0.2, 1.6))}
    path = tmp_path / "cal.yaml"
    save_calibration(path, cal)
    d = make_driver(emu, calibration=str(path))
    d.open()
    try:
        q = d.read_joints().positions
        assert q[0] == pytest.approx(100 * ct.RAD_PER_TICK, abs=1e-9)  # waist offset by 100
        raw = servo(emu, "gripper").get_present_rad()
        assert q[6] == pytest.approx(g.closed + (raw - 0.2) / 1.4 * g.span, abs=1e-6)
        target = q.copy()
        target[6] = g.closed  # fully closed in the description's unit -> motor at 0.2 rad
        d.write_joints(target)
        settle(d)
        assert ct.radians(servo(emu, "gripper").get(ct.GOAL_POSITION)) == pytest.approx(
            0.2, abs=ct.RAD_PER_TICK)
    finally:
        d.close()


def test_an_uncalibrated_arm_reading_out_of_range_is_refused(tmp_path):
    from robots.aloha.emulator.aloha import EmulatedAloha
    from robots.aloha.emulator.physics import ServoPhysics

    with (EmulatedAloha(tmp_path, ServoPhysics(), mount_offsets=2.0, seed=3) as emu,
          pytest.raises(DriverError, match="outside its range.*stack calibrate")):
        make_driver(emu).open()
