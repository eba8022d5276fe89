"""Orchestration of the CoRE-VLA control stack: CLI, config, run loop, executor, recorder."""
