"""Subcommands of the ``sheetmj`` CLI, one module each (see :mod:`sheetmj.cli`)."""
