#!/usr/bin/env python
"""Same as ``python -m magnav.repro.notebooks`` (kept for old command lines)."""

import sys

from magnav.repro.notebooks import main

if __name__ == "__main__":
    sys.exit(main())
