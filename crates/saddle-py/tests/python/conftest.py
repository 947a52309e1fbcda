"""Shared paths of the Python tests: the repository's problem and scenario files, and the
`saddle` binary cargo built into the same profile folder, when there is one."""

import os
from pathlib import Path

import pytest

import saddle

ROOT = Path(__file__).resolve().parents[4]
PROBLEMS = ROOT / "problems"
SCENARIOS = ROOT / "scenarios"


def saddle_binary():
    """`$SADDLE_BIN`, else `target/<profile>/saddle` beside the staged package
    (`target/python/stage-<profile>/saddle`), else None."""
    env = os.environ.get("SADDLE_BIN")
    if env:
        return Path(env)
    stage = Path(saddle.__file__).resolve().parent.parent
    if stage.name.startswith("stage-"):
        exe = stage.parent.parent / stage.name[len("stage-"):] / "saddle"
        if exe.is_file():
            return exe
    return None


@pytest.fixture
def cli():
    exe = saddle_binary()
    if exe is None:
        pytest.skip("no `saddle` binary in the profile folder (cargo build -p saddle-cli)")
    return exe
