"""``python -m scdepth_mini ...`` = the ``scdepth-mini`` command."""
import sys

from scdepth_mini.cli import main

sys.exit(main())
