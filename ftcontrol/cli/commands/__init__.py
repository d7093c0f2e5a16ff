"""One module per ``ftcontrol`` subcommand, all following one protocol.

A command module defines

- ``add_arguments(parser)``: add the command's own options to its
  `argparse.ArgumentParser` (the shared ones through `ftcontrol.cli.options`);
- ``run(args) -> int``: do the work for the parsed `argparse.Namespace` and return the
  exit code (0 success; 1 the command's own "no": a failed verdict, a diverged run, a
  counterexample);

and optionally ``DESCRIPTION`` and ``EPILOG`` (the text above and below the option list
of ``--help``, printed as written; the description defaults to the one-line help of
`ftcontrol.cli.COMMANDS`) and ``CONFLICTS`` (``(option, option, reason)`` triples
that must not be given together, refused by `ftcontrol.cli.check_usage`).

`ftcontrol.cli` builds the parser, adds ``--debug``, and turns whatever ``run``
raises into one line and an exit code (`ftcontrol.cli.failure`): an
`symbolic.errors.InputError` or `symbolic.errors.DerivationError` is exit 2 with its
message, so a command raises rather than prints its errors. Heavy imports (SymPy,
CasADi, Matplotlib) belong inside ``run``: ``--help`` loads every module.
"""
