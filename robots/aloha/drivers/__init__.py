"""Drivers behind robots/aloha/driver.py's boundary: the Dynamixel buses of a real ALOHA."""
