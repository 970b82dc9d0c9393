"""The DVC stages' entry scripts (``python stages/<stage>.py --help``); a package only so that the
layer contracts in pyproject.toml can name them."""
