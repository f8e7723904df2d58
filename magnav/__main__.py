"""``python -m magnav``: the command line (:mod:`magnav.cli`)."""

import sys

from magnav.cli import main

if __name__ == "__main__":
    sys.exit(main())
