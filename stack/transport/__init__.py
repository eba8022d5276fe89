"""Zenoh transport (DESIGN.md section 12): a policy served across machines, the robot's
streams on a key space, safe defaults. See docs/transport.md."""
