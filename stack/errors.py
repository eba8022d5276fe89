"""Bad input: the CLI prints the one-line message of any of these errors and exits 2."""

from robots.aloha.errors import RobotError


class UserError(Exception):
    """Bad input from a user (argument, config, checkpoint, fault spec, hardware setup).

    The message names the problem and the fix, in one line.
    """


class PolicyUnavailable(Exception):
    """The policy did not answer (its server is gone, its deadline passed): not a crash.
    The run loop drops that request and the watchdog decides (stack/runtime/channel.py)."""


# The layers below raise their own one-line errors (robots/ cannot import the stack);
# the CLI treats them as bad input alike: print the line, exit 2.
BAD_INPUT: tuple[type[Exception], ...] = (UserError, RobotError)
