"""``python -m slipmj`` is the ``slipmj`` command."""

import sys

from slipmj.cli import main

sys.exit(main())
