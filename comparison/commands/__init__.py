"""One module per command of ``python -m comparison``."""
