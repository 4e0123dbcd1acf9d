"""``python -m ocsuite``: the command line."""

import sys

from ocsuite.benchmarks.cli import main

sys.exit(main())
