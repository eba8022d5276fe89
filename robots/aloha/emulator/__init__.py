"""An emulated ALOHA: Dynamixel servos answering Protocol 2.0 on pseudo-terminals, with a
physics (the MuJoCo twin, or a servo model) behind the followers. For tests, benches and
drills of the real backend without hardware; `stack emulate` serves one."""
