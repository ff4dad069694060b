"""``python -m chase``: the ``chase`` command line."""
import sys

from chase.cli import main

sys.exit(main())
