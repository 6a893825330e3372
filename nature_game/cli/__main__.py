"""``python -m nature_game.cli``: the ``nature-game`` command."""

import sys

from nature_game.cli.commands import main

sys.exit(main())
