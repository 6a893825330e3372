"""The command line, ``nature-game`` (``docs/command_line.md``); :func:`main` is its entry.

The only layer of nature_game that imports :mod:`analysis`.
"""

from nature_game.cli.commands import build_parser, main

__all__ = ["build_parser", "main"]
