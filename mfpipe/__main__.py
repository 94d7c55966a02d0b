"""`python -m mfpipe`: the same command line as the `mfpipe` console script."""

import sys

from .cli import main

sys.exit(main())
