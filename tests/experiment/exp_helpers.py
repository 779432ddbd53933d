import pathlib

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
GALLERY = ROOT / "examples" / "experiments"

BASE = {
    "robot": {"name": "planar2"},
    "initial": {"q": [0.0, 0.0]},
    "controller": {"name": "PDGravity", "kp": [100.0, 50.0], "kd": [20.0, 8.0]},
    "reference": {"kind": "setpoint", "q": [0.5, 0.3]},
    "duration": 0.2,
}


@pytest.fixture
def write(tmp_path):
    """write(data, name="exp.yaml") -> path of a YAML file holding data (a dict or text)."""
    def _write(data, name="exp.yaml"):
        path = tmp_path / name
        path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
        return path

    return _write
