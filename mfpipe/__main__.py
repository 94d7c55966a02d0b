"""`python -m mfpipe`: the same command line as the `mfpipe` console script."""

import sys

from mfpipe.cli import main

sys.exit(main())
