"""``torquelab robots`` shows each robot's torque limits and damping (issue 14)."""

from torquelab.cli.main import main


def test_cli_listing_shows_torque_limits_and_damping(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    panda = out[out.index("panda"):out.index("pendulum")]
    assert "torque limits [N m]: 87 87 87 87 12 12 12 (effort)" in panda
    assert "damping B [N m s/rad]: 0.003 on every joint" in panda
    assert main(["robots", "ur5"]) == 0
    out = capsys.readouterr().out
    assert "150 150 150 28 28 28 (effort)" in out and "velocity limits [rad/s or m/s]: 3.15 3.15 3.15 3.2 3.2 3.2" in out
