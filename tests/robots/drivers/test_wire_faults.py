"""Each wire fault, injected by the emulated robot on real ptys, as the driver meets it:
a clear DriverError (never a wrong reading, never a bad command) and a recovery when it
clears. The last test kills a process driving the arms with SIGKILL: the servos' bus
watchdog stops them."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from robots.aloha.driver import DriverError
from robots.aloha.drivers import control_table as ct
from robots.aloha.emulator.aloha import EmulatedAloha
from robots.aloha.emulator.physics import ServoPhysics
from tests.robots.drivers.conftest import settle

REPO = Path(__file__).resolve().parents[3]


def reads(driver, n):
    """(good readings, errors) of n reads."""
    good, errors = [], []
    for _ in range(n):
        try:
            good.append(driver.read_joints().positions)
        except DriverError as e:
            errors.append(str(e))
    return good, errors


def test_lost_packets_fail_reads_and_never_give_a_wrong_one(emu, driver):
    truth = driver.read_joints().positions
    faults = emu.buses["follower_left"].faults
    faults.drop = 1.0
    with pytest.raises(DriverError, match="follower_left: sync read.*no status packet"):
        driver.read_joints()
    faults.drop = 0.3  # a packet storm
    good, errors = reads(driver, 20)
    assert good and errors and emu.buses["follower_left"].stats.dropped >= len(errors)
    assert all(np.array_equal(q, truth) for q in good)
    faults.drop = 0.0
    assert len(reads(driver, 11)[0]) >= 10  # the storm ended (a health check may report)


def test_corrupted_replies_are_caught_by_the_crc(emu, driver):
    truth = driver.read_joints().positions
    faults = emu.buses["follower_right"].faults
    faults.corrupt = 1.0
    with pytest.raises(DriverError, match="follower_right: sync read"):
        driver.read_joints()
    faults.corrupt = 0.5
    good, errors = reads(driver, 20)
    assert errors and emu.buses["follower_right"].stats.corrupted > 0
    assert all(np.array_equal(q, truth) for q in good)  # a flipped byte never gets through
    faults.corrupt = 0.0
    assert np.array_equal(driver.read_joints().positions, truth)


def test_a_servo_that_stops_answering_fails_the_read_until_it_answers(emu, driver):
    emu.buses["follower_left"].faults.silent = {7}
    with pytest.raises(DriverError, match="no status packet"):
        driver.read_joints()
    emu.buses["follower_left"].faults.silent = set()
    driver.read_joints()


def test_an_overloaded_servo_is_rebooted_and_holds_again(emu, driver):
    q = driver.read_joints().positions
    driver.write_joints(q)
    wrist = emu.servo("follower_left", "wrist_angle")
    with emu.buses["follower_left"].lock:
        wrist.fail(ct.HW_OVERLOAD)
    assert not wrist.torque  # shut down: the joint is limp until someone reboots it
    errors = []
    for _ in range(10):  # the health check comes within 10 steps
        try:
            driver.read_joints()
            driver.write_joints(q)
        except DriverError as e:
            errors.append(str(e))
    settle(driver)
    assert len(errors) == 1
    assert "id 7 hardware error 0x20 (overload): rebooted" in errors[0]
    assert wrist.torque and wrist.hardware_error == 0
    assert wrist.get(ct.GOAL_POSITION) == wrist.get(ct.PRESENT_POSITION)
    assert wrist.get(ct.BUS_WATCHDOG) > 0  # armed again


def test_a_servo_that_keeps_failing_is_reported_not_rebooted_forever(emu, driver):
    driver.write_joints(driver.read_joints().positions)
    settle(driver)
    arm = driver.arms["follower_left"]
    arm.reboots = arm.settings.max_reboots
    with emu.buses["follower_left"].lock:
        emu.servo("follower_left", "elbow").fail(ct.HW_OVERLOAD)
    with pytest.raises(DriverError, match="id 4 hardware error 0x20 .* again after 3 reboots"):
        arm.check_health()


def test_an_unplugged_adapter_fails_clearly_and_recovers_when_plugged_back(emu, driver):
    q = driver.read_joints().positions
    driver.write_joints(q)  # arms the watchdog
    settle(driver)
    bus = emu.buses["follower_right"]
    bus.unplug()
    with pytest.raises(DriverError, match="follower_right: .*adapter unplugged"):
        driver.read_joints()
    with pytest.raises(DriverError, match="follower_right: cannot open .*ttyDXL_puppet_right"):
        driver.read_joints()
    t_end = time.monotonic() + 0.15  # long enough for the right arm's watchdog to stop it
    while time.monotonic() < t_end:  # the stack goes on commanding both arms meanwhile
        with pytest.raises(DriverError, match="follower_right"):
            driver.write_joints(q)
        time.sleep(0.01)
    bus.plug()
    with pytest.raises(DriverError, match="follower_right: .*watchdog had stopped it: re-armed"):
        driver.read_joints()
    # re-armed by acknowledged writes, goals unlocked and set where each servo stands
    assert all(s.get(ct.BUS_WATCHDOG) > 0 for s in bus.servos.values())
    assert all(s.get(ct.GOAL_POSITION) == s.get(ct.PRESENT_POSITION) for s in bus.servos.values())
    np.testing.assert_array_equal(driver.read_joints().positions, q)


DRIVE = """
import sys, time, numpy as np
from robots.aloha.drivers.dynamixel import DynamixelAloha
d = DynamixelAloha(device=sys.argv[1], right=sys.argv[2], latency_ms=50)
d.open()
q0 = d.read_joints().positions
t0 = time.monotonic()
while True:
    d.read_joints()
    q = q0.copy()
    q[0] += 0.8 * (time.monotonic() - t0)  # the left waist turns at 0.8 rad/s
    d.write_joints(q)
    if time.monotonic() - t0 > 0.3:
        print("moving", flush=True)
    time.sleep(0.01)
"""


def test_kill_9_of_the_driving_process_stops_the_arms_within_the_watchdog(tmp_path):
    with EmulatedAloha(tmp_path, ServoPhysics(speed=4.0)) as emu:
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        proc = subprocess.Popen(
            [sys.executable, "-c", DRIVE, emu.port("follower_left"), emu.port("follower_right")],
            stdout=subprocess.PIPE, env=env, cwd=REPO)
        try:
            assert proc.stdout.readline().strip() == b"moving"
        finally:
            killed_at = time.monotonic()
            proc.send_signal(signal.SIGKILL)
            proc.wait()
        waist = emu.servo("follower_left", "waist")
        time.sleep(0.25)
        fired = waist.watchdog_fired_at
        assert fired is not None, "the watchdog never stopped the waist"
        assert fired - killed_at < 0.1 + 0.05  # 100 ms watchdog, plus one loop and slack
        stopped = waist.get_present_rad()
        time.sleep(0.1)
        assert waist.get_present_rad() == stopped and waist.torque  # holds, torque on
        assert any(e.bus == "follower_left" and "bus watchdog: stopped and holding: waist"
                   in e.text for e in emu.events)
