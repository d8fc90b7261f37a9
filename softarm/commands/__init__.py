"""Subcommands of the ``softarm`` CLI, one module each (see :mod:`softarm.cli`)."""
