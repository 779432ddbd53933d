"""Experiment files: every kind of bad input is one ValueError naming the file, the field path and
what is wrong; unknown fields are rejected, not ignored; loading never executes anything."""

import copy

import numpy as np
import pytest

import torquelab as tl
from torquelab.experiment import ExperimentError, build, load, validate

from exp_helpers import BASE


def bad(write, change, *, overrides=()):
    data = copy.deepcopy(BASE)
    change(data)
    path = write(data)
    with pytest.raises(ExperimentError) as info:
        ex, _ = load(path, overrides)
        build(ex, source=str(path), source_dir=str(path.parent))
    text = str(info.value)
    assert text.startswith(f"{path}: ") and "\n" not in text
    return text[len(str(path)) + 2:]


def test_a_good_file_validates_and_fills_the_defaults(write):
    ex, _ = load(write(BASE))
    assert ex.control_period == 1e-3 and ex.integrator.substeps == 1 and ex.integrator.method is None
    assert ex.seed == 0 and ex.model.mass_scale == 1.0 and ex.disturbances == []


@pytest.mark.parametrize("change, expected", [
    (lambda d: d.update(duration="2"), "duration: Input should be a valid number"),
    (lambda d: d.update(duration=True), "duration: Input should be a valid number"),
    (lambda d: d.update(duration=-1.0), "duration: Input should be greater than 0"),
    (lambda d: d.update(duration=float("nan")), "duration: Input should be a finite number"),
    (lambda d: d.pop("duration"), "duration: missing (required)"),
    (lambda d: d.pop("robot"), "robot: missing (required)"),
    (lambda d: d.update(durration=2.0), "durration: unknown field (expected one of: name, description, seed"),
    (lambda d: d["robot"].update(nmae="x"), "robot.nmae: unknown field (expected one of: name, urdf, options"),
    (lambda d: d["reference"].update(qq=1), "reference.qq: unknown field (expected one of: kind, q)"),
    (lambda d: d["reference"].update(kind="spiral"), "reference.kind: expected one of ['setpoint', 'cubic'"),
    (lambda d: d["reference"].pop("kind"), "reference: missing `kind`"),
    (lambda d: d["controller"].update(name="PDD"), "controller.name: no control law 'PDD'; expected one of"),
    (lambda d: d["controller"].update(kq=1.0), "controller.kq: neither a field of the controller block (name, label, "
     "bandwidth, damping_ratio, torque_controller, robust_design) nor a parameter of PDGravity (kp, kd)"),
    (lambda d: d["controller"].update(kp=[1.0, 2.0, 3.0]), "controller.kp: expected"),
    (lambda d: d["controller"].update(kp=[-1.0, 2.0]), "controller.kp: expected every entry > 0"),
    (lambda d: d["controller"].update(kp="big"), "controller.kp:"),
    (lambda d: d["initial"].update(q=[0.0, 0.0, 0.0]), "initial.q: expected 2 values (one per joint of 'planar2'), got 3"),
    (lambda d: d["initial"].update(q="nowhere"), "initial.q: 'planar2' has no pose 'nowhere' (its poses: zero, down, up)"),
    (lambda d: d["initial"].update(q=[0.0, "a"]), "initial.q: expected a number, a list of numbers or a pose name"),
    (lambda d: d["robot"].update(name="r2d2"), "robot.name: expected one of"),
    (lambda d: d["robot"].update(name=None, urdf="missing.urdf"), "robot.urdf: no such file"),
    (lambda d: d["robot"].update(urdf="x.urdf"), "robot: expected exactly one of robot.name"),
    (lambda d: d["robot"].update(options={"wheels": 4}), "robot: planar2: unknown keyword argument(s) ['wheels']"),
    (lambda d: d.update(integrator={"method": "RK45"}), "integrator.method: only for continuous runs"),
    (lambda d: d.update(control_period=None, integrator={"substeps": 2}), "integrator.substeps: only for sampled runs"),
    (lambda d: d.update(control_period=None, measurement={"q_noise": 0.1}), "measurement: noise and quantisation"),
    (lambda d: d.update(disturbances=[{"kind": "step", "torque": 1.0, "time": 1.0, "end": 0.5}]),
     "disturbances[0].end: expected a time after time = 1.0"),
    (lambda d: d.update(disturbances=[{"kind": "gust"}]), "disturbances[0].kind: expected one of ['constant', 'step', 'sinusoid'], got 'gust'"),
    (lambda d: d.update(disturbances=[{"kind": "constant", "torque": [1.0, 2.0, 3.0]}]),
     "disturbances[0].torque: expected 2 values"),
    (lambda d: d.update(measurement={"encoder_counts": 0}), "measurement.encoder_counts: Input should be greater than or equal to 1"),
    (lambda d: d.update(reference={"kind": "quintic", "q_end": [1.0, 1.0], "duration": 0.0}),
     "reference.duration: Input should be greater than 0"),
    (lambda d: d.update(reference={"kind": "via_points", "points": [[0, 0], [1, 1]], "times": [0.0, 1.0, 2.0]}),
     "reference.times: expected 2 times"),
    (lambda d: d.update(controller={"name": "VoltageDrive"}), "controller: VoltageDrive needs actuators"),
    (lambda d: d.update(controller={"name": "PD", "torque_controller": {"name": "PD"}}),
     "controller.torque_controller: only VoltageDrive takes an inner torque law"),
    (lambda d: d.update(model={"mass_error": 1.5}), "model.mass_error: Input should be less than 1"),
])
def test_bad_input_names_the_field(write, change, expected):
    assert expected in bad(write, change)


# issue 19.7: every unknown name gets its close match (difflib), whatever kind of name it is
@pytest.mark.parametrize("change, expected", [
    (lambda d: d["controller"].update(bandwith=20.0), "controller.bandwith: neither a field of the controller block "
     "(name, label, bandwidth, damping_ratio, torque_controller, robust_design) nor a parameter of PDGravity (kp, kd); "
     "did you mean 'bandwidth'?"),
    (lambda d: d.update(durration=2.0), "; did you mean 'duration'?"),
    (lambda d: d["robot"].update(nmae="planar2"), "robot.nmae: unknown field (expected one of: name, urdf, options"),
    (lambda d: d["controller"].update(name="PDGravty"), "; did you mean 'PDGravity'?"),
    (lambda d: d["robot"].update(name="planar3"), "got 'planar3'; did you mean 'planar2'?"),
    (lambda d: d["initial"].update(q="dwn"), "has no pose 'dwn' (its poses: zero, down, up); did you mean 'down'?"),
    (lambda d: d["reference"].update(kind="setpiont"), "got 'setpiont'; did you mean 'setpoint'?"),
    (lambda d: d.update(disturbances=[{"kind": "constnt", "torque": 1.0}]), "got 'constnt'; did you mean 'constant'?"),
    (lambda d: d["controller"].update(kdd=1.0), "did you mean 'kd'?"),
    (lambda d: d["robot"].update(options={"actuator": True}), "did you mean 'actuators'?"),
])
def test_unknown_names_get_the_close_match(write, change, expected):
    assert expected in bad(write, change)


def test_no_close_match_no_suggestion(write):
    assert "did you mean" not in bad(write, lambda d: d["controller"].update(xyzzy=1.0))
    assert "did you mean" not in bad(write, lambda d: d["robot"].update(name="r2d2"))


def test_the_controller_names_are_listed(write):
    text = bad(write, lambda d: d["controller"].update(name="nope"))
    for name in tl.control.available():
        assert name in text


def test_set_overrides_are_validated_like_the_file(write):
    path = write(BASE)
    ex, _ = load(path, ["duration=0.5", "controller.kp=[10, 20]", "reference.q=up"])
    assert ex.duration == 0.5 and ex.controller.parameters["kp"] == [10, 20] and ex.reference.q == "up"
    for item, expected in [("duration=abc", "duration: Input should be a valid number"),
                           ("controller.kpp=1", "controller.kpp: neither a field"),
                           ("nonsense", "--set: expected PATH=VALUE"),
                           ("duration.x=1", "--set duration.x: duration is a value"),
                           ("disturbances.3.torque=1", "disturbances has 0 entries"),
                           ("duration=[1, ", "--set duration: not a YAML value")]:
        with pytest.raises(ExperimentError, match=None) as info:
            load(path, [item])
        assert expected in str(info.value), (item, str(info.value))


@pytest.mark.parametrize("text, expected", [
    ("robot: !!python/object/apply:os.system ['echo hacked']\n", "not valid YAML"),
    ("a: &x [1, 2]\nb: *x\n", "aliases (*name) are not allowed"),
    ("duration: 1\nduration: 2\n", "the key 'duration' is given twice"),
    ("- 1\n- 2\n", "expected a mapping of fields"),
    ("robot: [\n", "not valid YAML"),
    ("[" * 5000, "not"),
])
def test_unsafe_or_malformed_yaml_is_refused(write, text, expected):
    with pytest.raises(ExperimentError if False else ValueError) as info:
        load(write(text))
    assert expected in str(info.value)


def test_yaml_exponent_without_dot_is_a_number(write):
    data = copy.deepcopy(BASE)
    text = __import__("yaml").safe_dump(data).replace("duration: 0.2", "duration: 2e-1")
    ex, _ = load(write(text))
    assert ex.duration == 0.2


def test_a_huge_file_is_refused(write):
    path = write("description: '" + "x" * 1_100_000 + "'\n")
    with pytest.raises(ValueError, match="at most 1000000 bytes"):
        load(path)


def test_validate_takes_plain_data_only():
    with pytest.raises(ExperimentError, match="expected a mapping"):
        validate(["robot"], "x.yaml")
