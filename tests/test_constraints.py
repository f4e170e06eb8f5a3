"""The venv the tests run in holds the pinned simulator, planner and numerics
(constraints.txt), the versions the demos and results were measured with."""

from importlib.metadata import version
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _pins() -> dict[str, str]:
    lines = (ROOT / "constraints.txt").read_text().splitlines()
    pairs = (line.split("==") for line in lines if line.strip() and not line.startswith("#"))
    return {name.strip(): ver.strip() for name, ver in pairs}


def test_the_environment_holds_the_pinned_versions():
    pins = _pins()
    assert {"mujoco", "ompl", "numpy"} <= pins.keys()
    assert {name: version(name) for name in pins} == pins
