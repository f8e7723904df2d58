#!/usr/bin/env python
"""Same as ``python -m magnav.repro.notebook_check`` (kept for old command lines)."""

import sys

from magnav.repro.notebook_check import main

if __name__ == "__main__":
    sys.exit(main())
