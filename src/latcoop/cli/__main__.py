"""``python -m latcoop.cli``: the same as the ``latcoop`` command."""

import sys

from latcoop.cli.main import main

sys.exit(main())
