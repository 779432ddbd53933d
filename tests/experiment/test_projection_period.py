"""A projected adaptive law in an experiment takes the run's control period (issue 19's leftover: SlotineLi with
``projection: true`` needed ``control_period`` repeated in its block)."""

import pytest

from torquelab.experiment import build, load
from torquelab.experiment._run import simulate_built

BASE = """robot: {name: planar2}
initial: {q: [0.0, 0.0]}
reference: {kind: setpoint, q: [0.2, 0.1]}
duration: 0.05
control_period: 0.002
"""


@pytest.mark.parametrize("block", ["{name: SlotineLi, lam: 5, kd: 2, gamma: 100, projection: true}",
                                   "{name: AdaptiveInverseDynamics, kp: 100, kd: 20, gamma: 1, projection: true}"])
def test_a_projected_law_gets_the_runs_control_period(tmp_path, block):
    path = tmp_path / "e.yaml"
    path.write_text(BASE + f"controller: {block}\n")
    ex, _ = load(str(path))
    built = build(ex, source=str(path), source_dir=str(tmp_path))
    assert built.law.projection and built.law.control_period == 0.002
    res = simulate_built(built)
    assert res.success and res.control_period == 0.002


def test_a_period_given_in_the_block_is_the_blocks(tmp_path):
    path = tmp_path / "e.yaml"
    path.write_text(BASE + "controller: {name: SlotineLi, lam: 5, kd: 2, gamma: 100, projection: true, "
                           "control_period: 0.001}\n")
    ex, _ = load(str(path))
    assert build(ex, source=str(path), source_dir=str(tmp_path)).law.control_period == 0.001
