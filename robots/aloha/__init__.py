"""The ALOHA: its description, the hardware interface and its backends."""
