"""Property: ``torquelab run`` on any generated experiment file ends in a result (exit 0 or 1) or one
line of error with exit 2, never a traceback (issue 20). The files mix valid blocks with wrong types,
unknown fields, odd keys and extreme numbers; the durations are tiny so each run takes milliseconds."""

import os

import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from torquelab.cli.main import main

EXAMPLES = 40  # each is one CLI run (a few hundred ms with the compiled path cached)

numbers = st.one_of(st.integers(-3, 3), st.integers(min_value=-(10**30), max_value=10**30),
                    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, 1e-320, 1e300, -1.0]))
scalars = st.one_of(numbers, st.booleans(), st.none(), st.text(max_size=8), st.sampled_from(["PD", "qz", "ready"]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                      st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=6)
joint = st.one_of(st.lists(st.floats(-1, 1), min_size=1, max_size=3), st.floats(-1, 1), values)

controllers = st.fixed_dictionaries(
    {"name": st.one_of(st.sampled_from(["PD", "PDGravity", "PID", "ComputedTorque", "Robust", "Adaptive",
                                        "PassivityBased", "VoltageDrive", "Nope"]), values)},
    optional={"bandwidth": st.one_of(st.floats(0.1, 50), numbers), "kp": joint, "kd": joint,
              "damping_ratio": numbers, "extra": values})
references = st.one_of(
    st.fixed_dictionaries({"kind": st.just("setpoint"), "q": joint}),
    st.fixed_dictionaries({"kind": st.sampled_from(["cubic", "quintic", "trapezoidal", "minimum_jerk"]),
                           "q_end": joint}, optional={"duration": numbers}),
    st.fixed_dictionaries({"kind": st.just("sinusoid"), "amplitude": joint, "frequency": joint}),
    st.fixed_dictionaries({"kind": values}),
    values)
files = st.fixed_dictionaries(
    {"robot": st.one_of(st.fixed_dictionaries({"name": st.sampled_from(["planar2", "pendulum", "nope"])}), values),
     "controller": st.one_of(controllers, values),
     "reference": references,
     "duration": st.one_of(st.sampled_from([0.002, 0.005, 0.01]), numbers)},
    optional={"seed": st.one_of(st.integers(0, 2**64), numbers), "initial": st.fixed_dictionaries({}, optional={
        "q": joint, "qd": joint}),
              "control_period": st.one_of(st.sampled_from([1e-3, 2e-3]), numbers),
              "measurement": st.fixed_dictionaries({}, optional={"q_noise": st.one_of(st.floats(0, 1e-3), numbers),
                                                                 "encoder_counts": numbers}),
              "disturbances": st.lists(st.fixed_dictionaries({"kind": st.sampled_from(["constant", "step"]),
                                                               "torque": joint}), max_size=2),
              "integrator": values, "max_speed": numbers, 1: values, "": values})


def _text(data) -> str:
    try:
        return yaml.safe_dump(data, allow_unicode=True, sort_keys=False)
    except (yaml.YAMLError, ValueError):
        return repr(data)


@settings(max_examples=EXAMPLES, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                        HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=files, raw=st.booleans())
def test_run_gives_a_result_or_one_line_of_error(tmp_path_factory, capsys, data, raw):
    folder = tmp_path_factory.mktemp("fuzz")
    path = folder / "exp.yaml"
    path.write_text(_text(data) if not raw else _text(data)[: max(1, len(_text(data)) // 2)])
    try:
        status = main(["run", str(path), "--no-plots", "-o", os.path.join(folder, "out")])
    except SystemExit as exc:  # argparse: a usage error is exit 2 too
        status = exc.code
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "Traceback" not in captured.out
    event(f"exit {status}")
    assert status in (0, 1, 2), status
    if status == 2:
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("torquelab run: error: "), captured.err


VALID = {"robot": {"name": "planar2"}, "controller": {"name": "PD", "bandwidth": 10.0},
         "reference": {"kind": "setpoint", "q": [0.1, 0.2]}, "duration": 0.005}
FIELDS = {"robot": st.one_of(
              st.fixed_dictionaries({"name": st.sampled_from(["planar2", "pendulum"])},
                                    optional={"payload": st.fixed_dictionaries({"mass": numbers})}), values),
          "controller": controllers, "reference": references, "duration": st.one_of(numbers, st.floats(0, 0.01)),
          "seed": st.one_of(st.integers(0, 2**64), numbers), "control_period": numbers,
          "initial": st.fixed_dictionaries({}, optional={"q": joint, "qd": joint}),
          "measurement": st.fixed_dictionaries({}, optional={"q_noise": st.one_of(st.floats(0, 1e-3), numbers),
                                                             "qd_noise": numbers, "encoder_counts": numbers}),
          "max_speed": numbers, "model": st.fixed_dictionaries({}, optional={"perturbation": numbers}),
          "disturbances": st.lists(st.fixed_dictionaries({"kind": st.sampled_from(["constant", "step", "sinusoid"]),
                                                           "torque": joint}), max_size=2)}


@settings(max_examples=EXAMPLES, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                        HealthCheck.too_slow, HealthCheck.data_too_large])
@given(changes=st.dictionaries(st.sampled_from(sorted(FIELDS)), st.none(), min_size=1, max_size=2).flatmap(
    lambda keys: st.fixed_dictionaries({k: FIELDS[k] for k in keys})))
def test_run_on_a_valid_file_with_one_or_two_fields_changed(tmp_path_factory, capsys, changes):
    folder = tmp_path_factory.mktemp("near")
    path = folder / "exp.yaml"
    path.write_text(_text({**VALID, **changes}))
    status = main(["run", str(path), "--no-plots", "-o", os.path.join(folder, "out")])
    captured = capsys.readouterr()
    event(f"exit {status}")
    assert "Traceback" not in captured.err and status in (0, 1, 2), (status, captured.err)
    if status == 2:
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("torquelab run: error: "), captured.err
