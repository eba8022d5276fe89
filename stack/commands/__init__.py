"""Implementations of the `stack` subcommands (stack/cli.py parses, these do)."""
