"""`stack calibrate` on an emulated ALOHA whose servo horns sit off (as assembled), and the
bad input of `stack emulate` / `stack calibrate`: one line, exit status 2."""

import numpy as np
import pytest

from stack.cli import main

pytest.importorskip("dynamixel_sdk")

from robots.aloha.description import load_description  # noqa: E402
from robots.aloha.driver import DriverError  # noqa: E402
from robots.aloha.drivers.dynamixel import DynamixelAloha  # noqa: E402
from robots.aloha.emulator.aloha import EmulatedAloha  # noqa: E402
from robots.aloha.emulator.physics import ServoPhysics  # noqa: E402

D = load_description()


def test_calibrate_makes_an_arm_with_offset_horns_read_its_pose(tmp_path, capsys):
    with EmulatedAloha(tmp_path / "dev", ServoPhysics(), mount_offsets=2.0, seed=3) as emu:
        cfg = emu.write_config(tmp_path / "emu.yaml")
        args = emu.robot_config(str(tmp_path / "emu.calibration.yaml"))["real"]
        with pytest.raises(DriverError, match="outside its range"):
            DynamixelAloha(device=args["device"], **args["driver_args"]).open()
        assert main(["calibrate", "--robot", str(cfg)]) == 0
        assert "calibration written to" in capsys.readouterr().out
        d = DynamixelAloha(device=args["device"], **args["driver_args"])
        d.open()
        q = d.read_joints().positions
        d.close()
    np.testing.assert_allclose(q, D.to_native(D.home, "real"), atol=2 * 2 * np.pi / 4096)
    assert (tmp_path / "emu.calibration.yaml").read_text().count("homing_offsets") == 4


@pytest.mark.parametrize("argv,message", [
    (["emulate", "--task", "fold", "--write-config", "emu.txt"], "give a .yaml path"),
    (["emulate", "--task", "fold", "--write-config", "e.yaml", "--physics", "servo",
      "--fault", "bus:follower_left:drop=2@1-2"], "probability in [0, 1]"),
    (["emulate", "--task", "fold", "--write-config", "e.yaml", "--physics", "servo",
      "--fault", "servo:follower_left:42:silent@1-2"], "has no servo 42"),
    (["emulate", "--task", "fold", "--write-config", "e.yaml", "--physics", "servo",
      "--fault", "bus:arm3:unplug@1"], "unknown arm 'arm3'"),
    (["calibrate", "--robot", "aloha_real"], "calibrate needs real.driver"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "e.yaml").exists()
