"""`stack bench ...`: measured performance figures, one module per subject."""
