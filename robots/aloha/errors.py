"""The robot layer's one error for bad setup or use (a config, the description, a backend).

Its message names the problem and the fix in one line; the stack's CLI prints it and
exits 2, as for its own bad input. Defined here so that `robots/` needs nothing above it.
"""


class RobotError(Exception):
    """A robot that cannot be set up or used as asked: no hardware, a bad config or
    description, a backend called out of order."""
