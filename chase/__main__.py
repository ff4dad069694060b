"""``python -m chase``: the ``chase`` command line."""
import sys

from chase.scenarios.cli.main import main

sys.exit(main())
