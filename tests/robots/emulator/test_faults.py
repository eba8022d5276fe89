"""The emulator's wire-fault schedule: specs parsed strictly, faults started and cleared."""

import pytest

from robots.aloha.emulator.aloha import PORT_NAMES
from robots.aloha.emulator.faults import FaultPlan, parse_fault
from robots.aloha.emulator.servo import Servo
from robots.aloha.emulator.wire import PtyBus

ARMS = tuple(PORT_NAMES)


def test_a_schedule_starts_and_clears_each_fault(tmp_path):
    bus = PtyBus("follower_left", tmp_path / "tty", [Servo(7, "XM540-W270")])
    bus.plug()
    specs = ["bus:follower_left:drop=0.3@1-2", "bus:follower_left:unplug@3-4",
             "servo:follower_left:7:silent@1-3", "servo:follower_left:7:overload@5"]
    plan = FaultPlan([parse_fault(s, ARMS) for s in specs], {"follower_left": bus})
    assert plan.update(0.5) == []
    assert plan.update(1.5) == ["start " + specs[0], "start " + specs[2]]
    assert bus.faults.drop == 0.3 and bus.faults.silent == {7}
    plan.update(3.5)
    assert bus.faults.drop == 0.0 and bus.faults.silent == set() and not bus.plugged
    plan.update(4.5)
    assert bus.plugged and not bus.servos[7].hardware_error
    plan.update(5.0)
    assert bus.servos[7].hardware_error and plan.update(100.0) == []  # cleared by a reboot
    bus.unplug()


@pytest.mark.parametrize("spec,message", [
    ("bus:follower_left:drop=0.3", "write bus:ARM"),
    ("bus:follower_left:melt@1", "unknown fault 'melt'"),
    ("bus:follower_left:drop=x@1", "malformed"),
    ("bus:follower_left:drop=0.1@3-2", "start < end"),
    ("servo:follower_left:silent@1", "write bus:ARM"),
])
def test_bad_specs_say_what_is_wrong(spec, message):
    with pytest.raises(ValueError, match=message):
        parse_fault(spec, ARMS)
