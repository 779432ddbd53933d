"""Regression tests for the defects a new user hit (issue 7, section 4) that have no other home."""

import subprocess
import sys

import numpy as np
import pytest

import torquelab as tl


def test_symbolic_is_a_lazy_attribute():
    """``import torquelab as tl; tl.symbolic`` works, and SymPy is not imported until then."""
    code = ("import sys, torquelab as tl; assert 'sympy' not in sys.modules; "
            "s = tl.symbolic; assert 'sympy' in sys.modules and s.__name__ == 'torquelab.symbolic'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_control_namespace_has_no_import_helpers():
    assert not {"importlib", "pkgutil"} & set(vars(tl.control))


def test_check_controller_reports_nan_once_not_as_hidden_state():
    class NaNLaw(tl.control.Controller):
        def controller(self, t, q, qd, ref, z):
            return np.full(q.shape, np.nan), np.zeros(0)

    with pytest.raises(tl.control.ControllerCheckError) as info:
        tl.control.check_controller(NaNLaw(), tl.robots.load("planar2"))
    assert "u is not finite" in str(info.value) and "hidden state" not in str(info.value)


def test_to_pandas_works_with_the_default_install():
    import importlib.metadata

    requires = importlib.metadata.requires("torquelab")
    assert any(r.startswith("pandas") and "extra" not in r for r in requires)


def test_pid_refuses_an_overflowing_back_calculation_gain():
    with pytest.raises(ValueError, match="tracking_time: the back-calculation gain"):
        tl.control.PID(1.0, 1.0, 1.0, u_max=1.0, tracking_time=1e-320, n=1)


def test_plot_panels_are_titled_with_the_joint_names():
    import matplotlib

    matplotlib.use("Agg")
    robot = tl.robots.load("ur5")
    res = tl.simulate(robot, tl.control.PDGravity(robot, 50.0, 5.0), tl.trajectory.Setpoint(robot.poses["home"]),
                      t_final=0.01, q0=robot.poses["home"])
    fig = tl.plot.joint_angles(res)
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert titles == list(robot.joint_names)
