import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def isolate_bin():
    """The `isolate` command line program (ISOLATE_BIN, else the repository's build)."""
    given = os.environ.get("ISOLATE_BIN")
    if given:
        return given
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "isolate"
        if p.exists():
            return str(p)
    found = shutil.which("isolate")
    if found:
        return found
    pytest.fail("no isolate binary: build it (cargo build) or set ISOLATE_BIN")


@pytest.fixture(scope="session")
def root():
    return ROOT
