"""Shared fixtures: a small synthetic mill kinematics (rigid rotation, made-up fields:
hetmill.kinematics.synthetic, imported here by the tests that build their own)."""
import os
from pathlib import Path

import pytest

from hetmill.kinematics import synthetic_mill_kinematics

# The commands the tests start (snakemake, its jobs, the stage CLIs) import this checkout's
# code, whichever checkout the installed `hetmill` points to.
REPO = Path(__file__).resolve().parents[1]
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")]))


@pytest.fixture(scope="session")
def mill_kinematics():
    return synthetic_mill_kinematics()
