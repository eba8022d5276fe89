"""One error type for bad input: the CLI prints its message on one line and exits 2."""


class UserError(Exception):
    """Bad input from a user (argument, config, checkpoint, fault spec, hardware setup).

    The message names the problem and the fix, in one line.
    """
