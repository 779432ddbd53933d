"""An experiment's controller.robust_design: rho and epsilon designed from a set, written so a rerun redesigns them."""

import copy

import numpy as np
import pytest

import torquelab as tl
from exp_helpers import BASE
from torquelab.experiment import ExperimentError, build, resolved, validate
from torquelab.experiment._run import simulate_built
from torquelab.robot import UncertaintySet

DESIGN = {"relative": 0.05, "per": "link", "error_bound": 0.02, "samples": 20}


def data(controller, **changes):
    d = copy.deepcopy(BASE)
    d.update({"controller": controller, "model": {"mass_scale": 1.04}, "control_period": 1e-4, "duration": 0.1,
              "reference": {"kind": "sinusoid", "amplitude": [0.5, 0.4], "frequency": [0.16, 0.2]}}, **changes)
    return d


def robust(**design):
    return {"name": "RobustInverseDynamics", "kp": 100.0, "kd": 20.0, "robust_design": {**DESIGN, **design}}


def test_the_block_designs_what_the_library_function_designs():
    b = build(validate(data(robust())))
    model = tl.robots.load("planar2").with_parameters(b.model.parameters)
    direct = tl.control.design_robust_inverse_dynamics(
        model, UncertaintySet.relative(model, 0.05, per="link"), b.reference, kp=100.0, kd=20.0, error_bound=0.02,
        t_final=0.1, samples=20, initial_error=float(np.linalg.norm(b.reference(0.0).qd)))
    assert (b.law.rho, b.law.epsilon) == (direct.rho, direct.epsilon)
    assert b.gains["rho"] == b.law.rho and b.design.tube > 0.02  # started off the reference: qd(0) = 0


def test_passivity_law_is_designed_too():
    b = build(validate(data({"name": "PassivityBasedRobust", "lam": 10.0, "kd": 20.0,
                             "robust_design": {**DESIGN, "payload_mass": [0.0, 0.2]}})))
    uset = UncertaintySet.relative(b.model, 0.05, per="link").with_payload((0.0, 0.2))
    assert b.law.rho == pytest.approx(uset.max_distance(b.model.parameters), rel=1e-12)


def test_the_resolved_file_redesigns_the_same_law_and_run():
    b = build(validate(data(robust())))
    d = resolved(b)
    assert "rho" not in d["controller"] and d["controller"]["robust_design"]["error_bound"] == 0.02
    again = build(validate(d))
    assert (again.law.rho, again.law.epsilon) == (b.law.rho, b.law.epsilon)
    r1, r2 = simulate_built(b), simulate_built(again)
    np.testing.assert_array_equal(r1.q, r2.q)


@pytest.mark.parametrize("controller, match", [
    ({**robust(), "rho": 5.0}, "rho: give it or robust_design"),
    ({"name": "ComputedTorque", "robust_design": DESIGN}, "no design from an uncertainty set.*RobustInverseDynamics"),
    (robust(relative=1.0), "relative"),
    (robust(error_bound=0.0), "error_bound"),
    (robust(per="joint"), "per"),
    (robust(payload_mass=[2.0]), "payload_mass"),
    (robust(tolerance=3), "tolerance"),
])
def test_bad_blocks_are_named(controller, match):
    with pytest.raises(ExperimentError, match=match):
        build(validate(data(controller)))


def test_a_set_no_rho_can_cover_is_refused_with_the_field():
    with pytest.raises(ExperimentError, match="controller.robust_design.*too wrong"):
        build(validate(data(robust(relative=0.0, payload_mass=[0.0, 3.0]))))
