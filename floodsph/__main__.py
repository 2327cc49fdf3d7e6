"""python -m floodsph: the same command line as the floodsph script."""

import sys

from floodsph.cli import main

sys.exit(main())
