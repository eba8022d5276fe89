"""The CoRE-VLA policy (torch only; no MuJoCo, zenoh or rerun)."""
