"""The emulated ALOHA (servo physics, no MuJoCo) and the Dynamixel driver opened on it."""

import pytest

pytest.importorskip("dynamixel_sdk")

from robots.aloha.drivers.dynamixel import DynamixelAloha  # noqa: E402
from robots.aloha.emulator.aloha import EmulatedAloha  # noqa: E402
from robots.aloha.emulator.physics import ServoPhysics  # noqa: E402


@pytest.fixture
def emu(tmp_path):
    robot = EmulatedAloha(tmp_path / "dev", ServoPhysics(), seed=0).start()
    yield robot
    robot.stop()


# The emulator shares two busy cores with the test: give a reply 2 x 50 ms, not 2 x 16 ms.
LATENCY_MS = 50.0


def make_driver(emu, **kw) -> DynamixelAloha:
    args = emu.robot_config()["real"]["driver_args"]
    args.update({"latency_ms": LATENCY_MS, **kw})
    return DynamixelAloha(device=emu.port("follower_left"), **args)


@pytest.fixture
def driver(emu):
    d = make_driver(emu)
    d.open()
    yield d
    d.close()


def settle(driver: DynamixelAloha) -> None:
    """A Sync Write has no reply: read once, so that the servos (one wire, in order) have
    taken every earlier packet before a test looks at their registers."""
    driver.read_joints()
