"""Sensor-health monitors, z_mod, reactions and command guards: plain logic over numpy."""
