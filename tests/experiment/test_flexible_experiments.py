"""Experiments on a flexible-joint plant: robot.elasticity, the laws' models, wrappers and errors."""

import copy

import numpy as np
import pytest

import torquelab as tl
from exp_helpers import BASE
from torquelab.experiment import ExperimentError, build, resolved, validate
from torquelab.experiment._run import simulate_built

ELASTIC = {"stiffness": 400.0, "motor_inertia": 0.05}


def flexible(controller, **changes):
    data = copy.deepcopy(BASE)
    data["robot"] = {"name": "planar2", "elasticity": dict(ELASTIC)}
    data["controller"] = controller
    data.update(changes)
    return data


def test_the_plant_is_flexible_and_each_law_gets_its_kind_of_model():
    rigid_law = build(validate(flexible({"name": "PDGravity"})))
    assert isinstance(rigid_law.plant, tl.robot.FlexibleRobot)
    assert isinstance(rigid_law.model, tl.Robot)  # the rigid limit: M + J
    q = np.array([0.2, 0.4])
    np.testing.assert_allclose(rigid_law.model.mass_matrix(q),
                               rigid_law.plant.links.mass_matrix(q) + 0.05 * np.eye(2), rtol=1e-14)
    fl = build(validate(flexible({"name": "FlexibleFeedbackLinearization", "pole": 12.0})))
    assert isinstance(fl.model, tl.robot.FlexibleRobot) and fl.law.pole == 12.0


def test_a_flexible_run_resolves_and_reruns_the_same():
    built = build(validate(flexible({"name": "FlexibleFeedbackLinearization"}, duration=0.2)))
    res = simulate_built(built)
    assert res.success, res.message
    again = simulate_built(build(validate(resolved(built))))
    np.testing.assert_array_equal(again.q, res.q)
    np.testing.assert_array_equal(again.q_motor, res.q_motor)


def test_a_disturbance_reaches_the_flexible_law_through_its_wrapper():
    d = {"kind": "constant", "torque": [3.0, 0.0]}
    clean = simulate_built(build(validate(flexible({"name": "FlexibleFeedbackLinearization"}, duration=0.3))))
    hit = simulate_built(build(validate(flexible({"name": "FlexibleFeedbackLinearization"}, duration=0.3,
                                                 disturbances=[d]))))
    assert hit.success, hit.message
    # at t = 0 both runs are in the same state: the commands differ by d exactly (an input disturbance)
    np.testing.assert_allclose(hit.u_commanded[0] - clean.u_commanded[0], [3.0, 0.0], rtol=0, atol=1e-12)
    assert np.abs(hit.q - clean.q).max() > 1e-4  # the disturbance moved the arm


@pytest.mark.parametrize("elasticity, expected", [
    ({"stiffness": 0.0, "motor_inertia": 0.05}, "robot.elasticity.stiffness: expected every entry > 0"),
    ({"stiffness": [1.0, -2.0], "motor_inertia": 0.05}, "robot.elasticity.stiffness: expected every entry > 0"),
    ({"stiffness": 100.0}, "robot.elasticity.motor_inertia: robot 'planar2' has no actuators"),
    ({"stiffness": [1.0, 2.0, 3.0], "motor_inertia": 0.05}, "robot.elasticity.stiffness: expected shape"),
])
def test_bad_elasticity_is_named(elasticity, expected):
    data = flexible({"name": "PDGravity"})
    data["robot"]["elasticity"] = elasticity
    with pytest.raises(ExperimentError, match=expected):
        build(validate(data))


def test_sensor_noise_on_a_full_state_law_is_refused_by_name():
    data = flexible({"name": "FlexibleFeedbackLinearization"}, measurement={"q_noise": 1e-4})
    with pytest.raises((ExperimentError, ValueError), match="measures a flexible-joint arm's full state"):
        build(validate(data))


def test_the_flexible_law_on_a_rigid_plant_is_refused_by_name():
    data = copy.deepcopy(BASE)
    data["controller"] = {"name": "FlexibleFeedbackLinearization"}
    with pytest.raises(ExperimentError, match="model: expected a FlexibleRobot"):
        build(validate(data))


def test_the_stiffness_sweep_shows_where_the_encoders_must_sit(tmp_path):
    # examples/sweeps/flexible_joint_stiffness.yaml: with nothing damping the springs, PD + gravity on link
    # encoders is unstable at every K (the loop's quartic lacks its s^3 term), on motor encoders it is stable
    import pathlib

    path = pathlib.Path(__file__).resolve().parents[2] / "examples" / "sweeps" / "flexible_joint_stiffness.yaml"
    frame = tl.sweep(path, output=tmp_path / "out", workers=1)
    link = frame[frame["robot.elasticity.measured"] == "link"]
    motor = frame[frame["robot.elasticity.measured"] == "motor"]
    assert len(link) == len(motor) == 4
    assert (motor["status"] == "ok").all() and (motor["max_error"] < 0.35).all()
    assert (link["max_error"] > 1.0).all()  # shaken apart (blown up, or on its way at the stiffest)
