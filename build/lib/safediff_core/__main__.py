"""``python -m safediff_core``: see :mod:`safediff_core.cli`."""

import sys

from safediff_core.cli import main

sys.exit(main())
