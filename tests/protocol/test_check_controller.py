"""The conformance check users run on their own controllers, and law discovery."""

import numpy as np
import pytest

import torquelab as tl
from torquelab.control import Controller, ControllerCheckError, check_controller


class Good(Controller):
    n_states = 1

    def controller(self, t, q, qd, ref, z):
        return -(q - ref.q) - qd, np.array([float(np.sum(q - ref.q))])


class Mutating(Good):
    def controller(self, t, q, qd, ref, z):
        q -= ref.q  # in place: corrupts the simulator's state
        return -q, np.zeros(1)


class Hidden(Good):
    def __init__(self):
        self.count = 0

    def controller(self, t, q, qd, ref, z):
        self.count += 1
        return np.full(q.shape, float(self.count)), np.zeros(1)


class BadShape(Good):
    def controller(self, t, q, qd, ref, z):
        return np.zeros(q.shape[0] + 1), np.zeros(1)


class NotFinite(Good):
    def controller(self, t, q, qd, ref, z):
        return np.full(q.shape, np.inf), np.zeros(1)


class BoolOutput(Good):
    def controller(self, t, q, qd, ref, z):
        return np.zeros(q.shape, dtype=bool), np.zeros(1)


class ComplexOutput(Good):
    def controller(self, t, q, qd, ref, z):
        return np.zeros(q.shape, dtype=complex), np.zeros(1)


class IntOutput(Good):
    """Integers are real numbers: accepted by the checker and by the run alike."""

    def controller(self, t, q, qd, ref, z):
        return np.zeros(q.shape, dtype=int), np.zeros(1, dtype=int)


class ThreeOutputs(Good):
    def controller(self, t, q, qd, ref, z):
        return np.zeros(q.shape), np.zeros(1), None


@pytest.fixture(scope="module")
def planar2():
    return tl.robots.load("planar2")


def test_builtin_and_conforming_laws_pass(planar2):
    check_controller(Good(), planar2)
    check_controller(tl.control.PD(10.0, 1.0), planar2)
    check_controller(tl.control.PDGravity(planar2, [10.0, 5.0], [1.0, 1.0]), planar2)
    check_controller(tl.control.ConstantTorque([1.0, 2.0]), planar2)


@pytest.mark.parametrize(
    "ctrl, match",
    [
        (Mutating(), "mutated its argument q"),
        (Hidden(), "different result"),
        (BadShape(), r"u has shape \(3,\), expected \(2,\)"),
        (NotFinite(), "u is not finite"),
        (BoolOutput(), "u has dtype bool, expected real numbers"),
        (ComplexOutput(), "u has dtype complex128, expected real numbers"),
        (ThreeOutputs(), r"expected a tuple \(u, z_dot\), got a tuple of length 3"),
    ],
)
def test_broken_laws_are_caught(planar2, ctrl, match):
    with pytest.raises(ControllerCheckError, match=match):
        check_controller(ctrl, planar2)


def test_a_law_for_another_robot_is_caught(planar2):
    with pytest.raises(ControllerCheckError, match="built for 6 joints"):
        check_controller(tl.control.PD(np.ones(6), np.ones(6)), planar2)


def test_gains_are_validated():
    with pytest.raises(ValueError, match="kp: expected every entry > 0"):
        tl.control.PD([1.0, -1.0], 1.0)
    with pytest.raises(ValueError, match="kd: expected the same length as kp"):
        tl.control.PD([1.0, 1.0], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"kp: expected shape \(2,\)"):
        tl.control.PDGravity(tl.robots.load("planar2"), [1.0, 1.0, 1.0], 1.0)
    with pytest.raises(ValueError, match="model: expected a torquelab Robot"):
        tl.control.PDGravity("planar2", 1.0, 1.0)


def test_every_law_is_discovered_without_registration():
    found = tl.control.available()
    assert {"PD", "PDGravity", "ConstantTorque"} <= set(found)
    assert all(issubclass(cls, Controller) for cls in found.values())
    assert "Controller" not in found


@pytest.mark.parametrize("ctrl, ok", [(IntOutput(), True), (BoolOutput(), False), (ComplexOutput(), False),
                                      (ThreeOutputs(), False)])
def test_the_run_and_the_checker_agree_on_outputs(planar2, ctrl, ok):
    """One rule (issue 7: the run's per-sample checks are the checker's)."""
    ref = tl.trajectory.Setpoint([0.0, 0.0])
    if ok:
        check_controller(ctrl, planar2)
        assert tl.simulate(planar2, ctrl, ref, t_final=0.01, q0=[0, 0]).success
    else:
        with pytest.raises(ControllerCheckError):
            check_controller(ctrl, planar2)
        with pytest.raises(ValueError, match="returned a bad output"):
            tl.simulate(planar2, ctrl, ref, t_final=0.01, q0=[0, 0])
