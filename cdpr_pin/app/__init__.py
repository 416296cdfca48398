"""The application layer: the ``cdpr`` command line, its subcommands and the demo."""
