"""The ``soid`` subcommands, one module each."""
