"""The policy's own error for bad input; the stack turns it into a one-line UserError."""


class PolicyError(ValueError):
    """Bad input to the policy (observation, config, checkpoint): the message names the fix."""
