"""``python -m dhkin.cli``: the same as the ``dhkin`` command."""

import sys

from dhkin.cli import main

sys.exit(main())
