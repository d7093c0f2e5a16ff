"""One module per ``ftcontrol`` subcommand: ``add_parser(subparsers, name, help)`` and ``run(args)``."""
