"""Shared fixtures: paths to the real data beside the repo, and the independent MCAP checker."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
DATA = SHARED / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not DATA.is_dir():
        pytest.fail(f"real data not found at {DATA} (clone the repo beside ../shared)")
    return DATA


def run_check_mcap(*paths: Path) -> list[dict]:
    """Run ../shared/tools/check-mcap (mcap with CRCs + TypeScript @mcap/core) and return its JSON lines."""
    tool = SHARED / "tools" / "check-mcap"
    env = {**os.environ, "PYTHON": sys.executable}
    proc = subprocess.run(["bash", str(tool), *map(str, paths)], capture_output=True, text=True, env=env,
                          timeout=600)
    lines = [json.loads(ln) for ln in proc.stdout.splitlines() if ln.strip().startswith("{")]
    assert proc.returncode == 0, f"check-mcap objected: {proc.stdout}\n{proc.stderr}"
    return lines


@pytest.fixture(scope="session")
def check_mcap():
    return run_check_mcap
