"""Shared pytest configuration."""

import os
from pathlib import Path

# External data: use the shared read-only folder beside the project when it exists (as in CI)
# and the caller has not pointed MAGNAV_DATA_DIR elsewhere; otherwise pooch fetches into a cache.
_shared = Path(__file__).resolve().parents[2] / "shared" / "data"
if _shared.is_dir():
    os.environ.setdefault("MAGNAV_DATA_DIR", str(_shared))
