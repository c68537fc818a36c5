"""Run the command line: ``python -m certify``."""

import sys

from certify.cli import console

sys.exit(console())
