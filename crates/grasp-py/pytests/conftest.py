"""Shared fixtures: the shared data folder and what the Rust API computes on it.

`cargo xtask test` sets GRASP_PY_REFERENCE to the folder written by
`cargo run -p grasp-py --example rust_reference -- DIR`; run by hand, the tests run that
example themselves. Nothing here skips: missing data or a failing build is an error.
"""
import json
import os
import subprocess
from pathlib import Path

import pytest

WORKSPACE = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def shared() -> Path:
    d = Path(os.environ.get("GRASP_SHARED", WORKSPACE.parent / "shared"))
    assert d.is_dir(), f"shared folder {d} is missing: set GRASP_SHARED to the folder with fixtures/"
    return d


@pytest.fixture(scope="session")
def reference_dir(tmp_path_factory) -> Path:
    given = os.environ.get("GRASP_PY_REFERENCE")
    if given:
        d = Path(given)
    else:
        d = tmp_path_factory.mktemp("rust_reference")
        cmd = ["cargo", "run", "--quiet", "-p", "grasp-py", "--example", "rust_reference", "--", str(d)]
        subprocess.run(cmd, cwd=WORKSPACE, check=True)
    assert (d / "reference.json").is_file(), f"{d}/reference.json is missing (run the rust_reference example)"
    return d


@pytest.fixture(scope="session")
def reference(reference_dir) -> dict:
    return json.loads((reference_dir / "reference.json").read_text())
