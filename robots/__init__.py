"""Hardware abstraction for the robots the stack supports."""
