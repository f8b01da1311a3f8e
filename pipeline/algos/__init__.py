"""One module per learning algorithm: what a recipe does in one call, a notebook does too."""
