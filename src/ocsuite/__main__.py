"""``python -m ocsuite``: the command line."""

import sys

from ocsuite.benchmarks.cli import main

if __name__ == "__main__":  # importing the module (a documentation tool inspecting the package) runs nothing
    sys.exit(main())
