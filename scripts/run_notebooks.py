#!/usr/bin/env python
"""Same as ``python -m magnav.notebooks`` (kept for old command lines)."""

import sys

from magnav.notebooks import main

if __name__ == "__main__":
    sys.exit(main())
