"""Subcommands of the ``uarm-tui`` CLI, one module each."""
