"""From an experiment file to the objects of a run: plant, model, law, reference, options.

Every error names the file, the field path and what is wrong, in one line
(an :class:`ExperimentError`, a ``ValueError``).
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import ValidationError

from .._validation import close_match
from . import _schema as S
from .._budget import check_run_bytes, log_bytes
from ._wrappers import Disturbance, Disturbed, Measured

__all__ = ["ExperimentError", "Built", "load", "validate", "build", "apply_override", "resolved"]

# independent random streams of one seed: np.random.default_rng([seed, stream])
STREAM_MODEL, STREAM_NOISE = 1, 2
_MAX_ERRORS = 3  # problems listed in one message


class ExperimentError(ValueError):
    """A bad experiment: ``FILE: FIELD.PATH: what is wrong`` (one line)."""


# ------------------------------------------------------------------ validation
_BLOCKS: dict[str, type] = {"robot": S.RobotBlock, "actuators": S.ActuatorBlock, "model": S.ModelBlock,
                            "payload": S.PayloadBlock, "elasticity": S.ElasticityBlock,
                            "initial": S.InitialBlock, "integrator": S.IntegratorBlock,
                            "measurement": S.MeasurementBlock, "controller": S.ControllerBlock,
                            "compare": S.ControllerBlock, "torque_controller": S.ControllerBlock}
_REF_TAGS = {cls.model_fields["kind"].annotation.__args__[0]: cls for cls in S.REFERENCE_BLOCKS}
_DIST_TAGS = {cls.model_fields["kind"].annotation.__args__[0]: cls for cls in S.DISTURBANCE_BLOCKS}


def _path(loc: tuple) -> tuple[str, type | None]:
    """The user's field path of a pydantic location (union tags dropped) and the block it is in."""
    parts: list[str] = []
    block: type | None = S.Experiment
    for i, item in enumerate(loc):
        if isinstance(item, int):
            if parts:
                parts[-1] += f"[{item}]"
            else:  # a key that is a number at the top level (``1: x``): its own path
                parts.append(f"[{item}]")
            continue
        top = loc[0]
        if i > 0 and top == "reference" and item in _REF_TAGS and len(parts) == 1:
            block = _REF_TAGS[item]
            continue
        if i > 0 and top == "disturbances" and item in _DIST_TAGS and len(parts) == 1:
            block = _DIST_TAGS[item]
            continue
        parts.append(str(item))
        if i < len(loc) - 1:
            block = _BLOCKS.get(str(item), block if str(item) in ("reference", "disturbances") else None)
    return ".".join(parts), block


def _fields(block: type | None) -> str:
    if block is None:
        return ""
    return f" (expected one of: {', '.join(block.model_fields)})"


def _describe(error: dict) -> str:
    path, block = _path(tuple(error["loc"]))
    kind, msg = error["type"], error["msg"]
    if kind == "extra_forbidden":
        known = block if '.' in path or block is not S.Experiment else S.Experiment
        text = f"unknown field{_fields(known)}"
        if known is not None:
            text += close_match(path.rpartition(".")[2], known.model_fields)
    elif kind == "missing":
        text = "missing (required)"
    elif kind == "union_tag_not_found":
        text = "missing `kind`"
    elif kind == "literal_error" and isinstance(error.get("input"), str):
        import re

        tags = re.findall(r"'([^']*)'", str((error.get("ctx") or {}).get("expected", "")))
        return f"{path}: expected one of {tags}, got {error['input']!r}{close_match(error['input'], tags)}"
    elif kind == "union_tag_invalid":
        ctx = error.get("ctx") or {}
        tags = [t.strip().strip("'") for t in str(ctx.get("expected_tags", "")).split(",") if t.strip()]
        got_tag = ctx.get("tag")
        path = f"{path}.kind" if path else "kind"
        return f"{path}: expected one of {tags}, got {got_tag!r}{close_match(got_tag, tags)}"
    else:
        text = msg.removeprefix("Value error, ")
        # "name: no control law ..." from a block's own check: join the paths
        head, sep, rest = text.partition(": ")
        if sep and head.replace(".", "").replace("_", "").isalnum() and " " not in head:
            path = f"{path}.{head}" if path else head
            text = rest
    got = error.get("input")
    if kind not in ("missing", "extra_forbidden", "value_error") and not isinstance(got, (dict, list)):
        text += f", got {got!r:.60}"
    return f"{path or '(top level)'}: {text}"


def validate(data: Any, source: str = "experiment", *, folder: str | os.PathLike | None = None) -> S.Experiment:
    """The checked experiment of plain data (a parsed file).

    Parameters
    ----------
    data : mapping
        As read from the YAML file.
    source : str
        The file's name, for messages.
    folder : str or path-like, optional
        The file's folder: a controller named ``module:Class`` is looked for
        as ``module.py`` there first (then on the Python path); see
        :func:`torquelab.control.find_law`.

    Returns
    -------
    Experiment
    """
    if not isinstance(data, dict):
        raise ExperimentError(f"{source}: expected a mapping of fields, got {type(data).__name__}")
    for key in data:
        if not isinstance(key, str):
            raise ExperimentError(f"{source}: {key!r:.40}: expected a field name (text) at the top level, got "
                                  f"{type(key).__name__} {key!r:.40}{_fields(S.Experiment)}")
    try:
        return S.Experiment.model_validate(data, context={"folder": None if folder is None else os.fspath(folder)})
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        text = "; ".join(_describe(e) for e in errors[:_MAX_ERRORS])
        if len(errors) > _MAX_ERRORS:
            text += f" (and {len(errors) - _MAX_ERRORS} more)"
        raise ExperimentError(f"{source}: {text}") from None


def apply_override(data: dict[str, Any], assignment: str) -> None:
    """Set one field of the parsed file from ``PATH=VALUE`` (``--set``), in place.

    ``PATH`` is dotted (``controller.kp``, ``disturbances.0.torque``); ``VALUE``
    is YAML (``200``, ``[1, 2]``, ``null``, ``PD``). The result is validated
    like the file itself.

    Parameters
    ----------
    data : dict
        The parsed experiment file.
    assignment : str
        ``PATH=VALUE``.
    """
    from ._yaml import parse_value

    if not isinstance(assignment, str) or "=" not in assignment:
        raise ExperimentError(f"--set: expected PATH=VALUE, got {assignment!r}")
    path, _, text = assignment.partition("=")
    keys = path.strip().split(".")
    if not all(keys):
        raise ExperimentError(f"--set: expected a dotted field path like controller.kp, got {path!r}")
    try:
        value = parse_value(text, f"--set {path}")
    except ValueError as exc:
        raise ExperimentError(str(exc)) from None
    node: Any = data
    for i, key in enumerate(keys):
        last = i == len(keys) - 1
        where = ".".join(keys[: i + 1])
        if isinstance(node, list):
            if not key.isdigit() or int(key) >= len(node):
                raise ExperimentError(f"--set {path}: {'.'.join(keys[:i])} has {len(node)} entries; "
                                      f"expected an index below that, got {key!r}")
            if last:
                node[int(key)] = value
            else:
                node = node[int(key)]
            continue
        if not isinstance(node, dict):
            raise ExperimentError(f"--set {path}: {'.'.join(keys[:i])} is a value, not a block with fields")
        if last:
            node[key] = value
        else:
            if node.get(key) is None:
                if keys[i + 1].isdigit():
                    raise ExperimentError(f"--set {path}: {where} has 0 entries; expected an index below that, "
                                          f"got {keys[i + 1]!r}")
                node[key] = {}
            node = node[key]
            if not isinstance(node, (dict, list)):
                raise ExperimentError(f"--set {path}: {where} is a value, not a block with fields")


def load(path: str | os.PathLike, overrides: list[str] | tuple[str, ...] = ()) -> tuple[S.Experiment, dict]:
    """Read, override and validate an experiment file.

    Parameters
    ----------
    path : str or path-like
        The YAML file.
    overrides : sequence of str
        ``PATH=VALUE`` assignments, applied in order before validation.

    Returns
    -------
    (Experiment, dict)
        The checked experiment and the plain data it came from.
    """
    from ._yaml import load_yaml

    path = os.fspath(path)
    data = load_yaml(path)
    for item in overrides:
        try:
            apply_override(data, item)
        except ExperimentError as exc:
            raise ExperimentError(f"{path}: {exc}") from None
    return validate(data, path, folder=os.path.dirname(os.path.abspath(path))), data


# ------------------------------------------------------------------ building
@dataclass(frozen=True, eq=False)
class Built:
    """The objects of one run of an experiment.

    Attributes
    ----------
    experiment : Experiment
        As validated (with ``controller`` the law this run uses).
    label : str
        The law's name in tables and plots.
    plant, model : Robot
        The robot simulated, and the controller's model of it.
    law : Controller
        The control law, sized, before any disturbance or measurement wrapper.
    controller : Controller
        What the simulator runs: ``law`` with the disturbance and the sensors.
    reference : Trajectory
    options : dict
        Keyword options of :func:`torquelab.simulate` (t_final, q0, ...).
    disturbance : Disturbance or None
    source_dir : str
        The folder relative paths (URDF) are taken from.
    gains : dict
        The law's constructor arguments as used (defaults filled in; designed ones too).
    design : RobustDesign or None
        What the controller block's ``robust_design`` designed.
    """

    experiment: S.Experiment
    label: str
    plant: Any
    model: Any
    law: Any
    controller: Any
    reference: Any
    options: dict[str, Any]
    disturbance: Disturbance | None
    source_dir: str
    gains: dict[str, Any] = field(default_factory=dict)
    design: Any = None


def _fail(source: str, where: str, exc: Exception) -> ExperimentError:
    text = " ".join(str(exc).split())
    head, sep, rest = text.partition(": ")
    if sep and " " not in head and head.replace("_", "").replace(".", "").replace("[", "").replace("]", "").isalnum():
        return ExperimentError(f"{source}: {where}.{head}: {rest}")
    return ExperimentError(f"{source}: {where}: {text}")


def _joints(value: Any, robot, where: str, source: str) -> np.ndarray:
    n = robot.n
    if isinstance(value, str):
        if value not in robot.poses:
            raise ExperimentError(f"{source}: {where}: {robot.name!r} has no pose {value!r} "
                                  f"(its poses: {', '.join(robot.poses) or 'none'}){close_match(value, robot.poses)}")
        return np.array(robot.poses[value], dtype=float)
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.shape == (1,):
        return np.full(n, arr[0])
    if arr.shape != (n,):
        raise ExperimentError(f"{source}: {where}: expected {n} values (one per joint of {robot.name!r}), "
                              f"got {arr.shape[0]}")
    return arr


def _robot(block: S.RobotBlock, source_dir: str, source: str):
    from .. import robots
    from ..robot import Actuator, from_urdf

    try:
        if block.name is not None:
            robot = robots.load(block.name, **block.options)
        else:
            path = os.path.join(source_dir, block.urdf)
            if not os.path.lexists(path):  # a folder, pipe or device: from_urdf says what it is
                raise ExperimentError(f"{source}: robot.urdf: no such file {path!r}")
            robot = from_urdf(path, **block.options)
    except ExperimentError:
        raise
    except (ValueError, TypeError, OSError) as exc:
        text = " ".join(str(exc).split())
        if block.urdf is not None:
            raise ExperimentError(f"{source}: robot.urdf: {text.removeprefix('path: ')}") from None
        where = "robot.name" if text.startswith("name:") else "robot"
        raise ExperimentError(f"{source}: {where}: {text.removeprefix('name: ')}") from None
    if block.actuators is not None:
        motors = [Actuator(**a.model_dump()) for a in block.actuators]
        if len(motors) == 1:
            motors = motors * robot.n
        if len(motors) != robot.n:
            raise ExperimentError(f"{source}: robot.actuators: expected 1 or {robot.n} actuators, got {len(motors)}")
        try:
            robot = robot.with_actuators(motors)
        except ValueError as exc:
            raise _fail(source, "robot.actuators", exc) from None
    return robot


def _payload(robot, block: S.PayloadBlock | None, source: str):
    if block is None:
        return robot
    try:
        return robot.with_payload(block.mass, com=block.com, inertia=block.inertia, frame=block.frame)
    except ValueError as exc:
        raise _fail(source, "robot.payload", exc) from None


def _elastic(robot, block: S.ElasticityBlock, source: str):
    """``robot.with_elasticity`` of the block's springs and motors (scalars are every joint's)."""
    try:
        return robot.with_elasticity(block.stiffness, damping=block.damping, motor_inertia=block.motor_inertia,
                                     motor_damping=block.motor_damping, measured=block.measured)
    except ValueError as exc:
        raise _fail(source, "robot.elasticity", exc) from None


def _model(plant, block: S.ModelBlock, seed: int, source: str):
    n = plant.n
    if block.perturbation > 0:
        try:
            plant = plant.perturbed(block.perturbation, seed=seed, which=block.perturb)
        except ValueError as exc:
            raise _fail(source, "model", exc) from None
    scale = np.full(n, block.mass_scale)
    if block.mass_error > 0:
        rng = np.random.default_rng([seed, STREAM_MODEL])
        scale = scale * (1.0 + rng.uniform(-block.mass_error, block.mass_error, n))
    if np.all(scale == 1.0):
        return plant
    theta = plant.parameters.copy()
    for k in range(n):
        theta[10 * k : 10 * k + 10] *= scale[k]  # m, m c, I about the joint: the centre of mass stays put
    try:
        return plant.with_parameters(theta)
    except ValueError as exc:
        raise _fail(source, "model", exc) from None


def _reference(block, robot, q0: np.ndarray, source: str):
    from .. import trajectory as tr

    kind = block.kind

    def j(name, value):
        return q0.copy() if value is None else _joints(value, robot, f"reference.{name}", source)

    def vec(name, value):
        return _joints(value, robot, f"reference.{name}", source)

    def xyz(name, value):
        arr = np.asarray(value, dtype=float)
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise ExperimentError(f"{source}: reference.{name}: expected 3 finite numbers, got {value!r}")
        return arr

    try:
        if kind in ("circle", "line"):
            start = robot.frame_pose(q0)  # the tool's pose at initial.q: the path starts there
            if kind == "line":
                from ..robot import rotation_exp

                end = start.copy()
                end[:3, 3] += xyz("offset", block.offset)
                end[:3, :3] = rotation_exp(xyz("rotation", block.rotation)) @ start[:3, :3]
                return tr.line(start, end, block.duration)
            probe = tr.circle(np.zeros(3), block.radius, xyz("normal", block.normal), block.period,
                              rotation=start[:3, :3])
            center = start[:3, 3] - probe(0.0).pose[:3, 3]  # so that the circle starts at the tool
            return tr.circle(center, block.radius, xyz("normal", block.normal), block.period, rotation=start[:3, :3])
        if kind == "setpoint":
            return tr.Setpoint(j("q", block.q))
        if kind in ("cubic", "quintic", "minimum_jerk"):
            builder = {"cubic": tr.cubic, "quintic": tr.quintic, "minimum_jerk": tr.minimum_jerk}[kind]
            return builder(j("q_start", block.q_start), j("q_end", block.q_end), block.duration)
        if kind == "trapezoidal":
            return tr.trapezoidal(j("q_start", block.q_start), j("q_end", block.q_end),
                                  qd_max=vec("qd_max", block.qd_max), qdd_max=vec("qdd_max", block.qdd_max),
                                  duration=block.duration)
        if kind == "via_points":
            points = np.array([vec(f"points[{i}]", p) for i, p in enumerate(block.points)])
            if len(block.times) != len(points):
                raise ExperimentError(f"{source}: reference.times: expected {len(points)} times (one per point), "
                                      f"got {len(block.times)}")
            return tr.via_points(points, block.times)
        return tr.sinusoid(vec("amplitude", block.amplitude), vec("frequency", block.frequency),
                           offset=j("offset", block.offset), phase=vec("phase", block.phase))
    except ExperimentError:
        raise
    except ValueError as exc:
        raise _fail(source, "reference", exc) from None


def _design(cls, block: S.ControllerBlock, model, kwargs: dict, reference, t_final: float, x0: float, where: str,
            source: str):
    """The law designed from the block's robust_design (its ``designs`` arguments chosen by ``cls.design``)."""
    from ..robot import UncertaintySet

    rd = block.robust_design
    try:
        uset = UncertaintySet.relative(model, rd.relative, per=rd.per, which=rd.which)
        if rd.payload_mass is not None:
            uset = uset.with_payload(rd.payload_mass, com=rd.payload_com)
    except ValueError as exc:
        raise _fail(source, f"{where}.robust_design", exc) from None
    options = {k: v for k, v in kwargs.items() if k not in cls.designs and k != "model"}
    try:
        return cls.design(model, uset, reference, error_bound=rd.error_bound, t_final=t_final, samples=rd.samples,
                          initial_error=x0, **options)
    except (ValueError, TypeError) as exc:
        raise _fail(source, f"{where}.robust_design", exc) from None


def _law(block: S.ControllerBlock, model, q0: np.ndarray, where: str, source: str, folder: str | None = None,
         control_period: float | None = None, reference=None, t_final: float | None = None,
         initial_error: float = 0.0):
    """(law, gains as used, design or None) for a controller block; a law with a projected (discrete) update
    (``projection: true``) gets the experiment's ``control_period`` unless its block gives one."""
    from ..control import find_law

    try:
        cls = find_law(block.name, folder=folder)
    except ValueError as exc:
        raise _fail(source, where, exc) from None
    given = block.parameters
    params = S._law_parameters(cls)
    if block.name == "VoltageDrive":
        inner_block = block.torque_controller or S.ControllerBlock(name="PDGravity", bandwidth=block.bandwidth,
                                                                 damping_ratio=block.damping_ratio)
        if inner_block.name == "VoltageDrive":
            raise ExperimentError(f"{source}: {where}.torque_controller: expected a torque law, got VoltageDrive")
        inner, inner_gains, design = _law(inner_block, model, q0, f"{where}.torque_controller", source, folder,
                                          control_period, reference, t_final, initial_error)
        if model.actuators is None:
            raise ExperimentError(f"{source}: {where}: VoltageDrive needs actuators, and {model.name!r} has none "
                                  "(robot.actuators, or a robot option such as actuators: true)")
        try:
            law = cls(inner, list(model.actuators))
        except ValueError as exc:
            raise _fail(source, where, exc) from None
        return law, {"torque_controller": {"name": inner_block.name, **inner_gains}}, design
    designed = getattr(cls, "designs", ()) if block.robust_design is not None else ()
    missing = [p for p in params if p not in given and p not in designed]
    defaults: dict[str, Any] = {}
    if missing:  # what the law declares (its default_gains), where it has any
        try:
            defaults = cls.default_gains(model, q0, bandwidth=block.bandwidth, damping_ratio=block.damping_ratio) \
                or {}
        except ValueError as exc:
            raise _fail(source, where, exc) from None
    args = {**{k: v for k, v in defaults.items() if k in missing}, **given}
    kwargs = dict(args)
    import inspect

    accepted = inspect.signature(cls.__init__).parameters
    if "model" in accepted:
        kwargs["model"] = model
    if "control_period" in accepted and "control_period" not in given and kwargs.get("projection") is True \
            and control_period is not None:
        kwargs["control_period"] = args["control_period"] = control_period  # the run's: written back as used
    design = None
    if designed:
        design = _design(cls, block, model, kwargs, reference, t_final, initial_error, where, source)
        law = design.law
    else:
        try:
            law = cls(**kwargs)
        except (ValueError, TypeError) as exc:
            raise _fail(source, where, exc) from None
    from ..control import sized

    from .._spec import jsonable
    from ..control import available

    law = sized(law, model.n)
    used = {}
    # torquelab's laws keep each argument as an attribute of its name (normalised: per-joint arrays); a user's law
    # need not (its `lam` may be stored as an array of its scalar argument), so its arguments are written as given
    own = available().get(block.name) is cls
    for p in params:
        value = getattr(law, p, args.get(p)) if own else args.get(p)
        if p in args or value is not None or p in designed:
            try:
                used[p] = jsonable(value)
            except TypeError:
                used[p] = args.get(p)
    return law, used, design


def _disturbance(blocks, robot, source: str) -> Disturbance | None:
    if not blocks:
        return None
    terms = []
    for i, b in enumerate(blocks):
        where = f"disturbances[{i}]"

        def vec(name, value):
            return _joints(value, robot, f"{where}.{name}", source)

        if b.kind == "constant":
            terms.append(("constant", vec("torque", b.torque)))
        elif b.kind == "step":
            terms.append(("step", vec("torque", b.torque), b.time, b.end))
        else:
            f = vec("frequency", b.frequency)
            if np.any(f <= 0):
                raise ExperimentError(f"{source}: {where}.frequency: expected every entry > 0, got {f.tolist()}")
            terms.append(("sinusoid", vec("amplitude", b.amplitude), f, vec("phase", b.phase)))
    return Disturbance(terms, robot.n)


def build(experiment: S.Experiment, *, source: str = "experiment", source_dir: str = ".",
          controller: S.ControllerBlock | None = None) -> Built:
    """The plant, model, law, reference and options of an experiment.

    Parameters
    ----------
    experiment : Experiment
        Validated.
    source : str
        The file's name, for messages.
    source_dir : str
        Where relative paths are taken from (the file's folder).
    controller : ControllerBlock, optional
        Run this law instead of ``experiment.controller`` (``compare``).

    Returns
    -------
    Built
    """
    from ..control import check_protocol

    ex = experiment
    block = controller or ex.controller
    if controller is not None:  # this run's experiment is the file with this law: what its resolved file says
        ex = ex.model_copy(update={"controller": controller})
    bare = _robot(ex.robot, source_dir, source)
    plant = _payload(bare, ex.robot.payload, source)
    model = _model(plant if ex.model.payload_known else bare, ex.model, ex.seed, source)
    q0 = _joints(ex.initial.q, plant, "initial.q", source)
    qd0 = _joints(ex.initial.qd, plant, "initial.qd", source)
    reference = _reference(ex.reference, plant, q0, source)
    if ex.robot.elasticity is not None:  # the plant's springs; the law's model: flexible or its rigid limit
        plant = _elastic(plant, ex.robot.elasticity, source)
        flexible_model = _elastic(model, ex.robot.elasticity, source)
        from ..control import find_law

        try:
            wants_state = getattr(find_law(block.name, folder=source_dir), "measures", "output") == "state"
        except ValueError as exc:
            raise _fail(source, "controller", exc) from None
        model = flexible_model if wants_state else flexible_model.rigid_limit()
    initial_error = 0.0
    if block.robust_design is not None and getattr(reference, "kind", "joint") == "joint":
        r0 = reference(0.0)  # the design's tube must hold the start: |[q0 - q_d(0); qd0 - qd_d(0)]|
        initial_error = float(np.linalg.norm(np.concatenate([q0 - r0.q, qd0 - r0.qd])))
    law, gains, design = _law(block, model, q0, "controller", source, source_dir, ex.control_period, reference,
                              ex.duration, initial_error)
    n_states, output, kind, update = check_protocol(law)
    ref_kind = getattr(reference, "kind", "joint")
    if kind != ref_kind:
        raise ExperimentError(f"{source}: reference: {block.name} takes {kind!r} references, got a {ref_kind!r} "
                              f"one (reference.kind {ex.reference.kind!r})")
    if (ex.reference.kind == "circle" and ex.reference.start_on_path and not np.any(qd0)):
        # start on the circle at its speed: the least-squares joint rates of the path's twist at t = 0
        qd0 = np.linalg.lstsq(plant.jacobian(q0, kind="geometric"), reference(0.0).velocity, rcond=None)[0]
    run = law
    T = ex.control_period
    if ex.measurement.q_noise != 0.0 or ex.measurement.qd_noise != 0.0 or ex.measurement.encoder_counts:
        m = ex.measurement
        sd_q = _joints(m.q_noise, plant, "measurement.q_noise", source)
        sd_qd = _joints(m.qd_noise, plant, "measurement.qd_noise", source)
        for name, sd in (("q_noise", sd_q), ("qd_noise", sd_qd)):
            if np.any(sd < 0):
                raise ExperimentError(f"{source}: measurement.{name}: expected standard deviations >= 0, "
                                      f"got {sd.tolist()}")
        samples = max(1, math.ceil(ex.duration / T - 1e-9)) + 1
        # the noise tables and the run's log together, before either is allocated (the simulator checks
        # only its log, after the noise would have been drawn)
        need = log_bytes(samples, plant.n, n_states) + 16 * samples * plant.n
        try:
            check_run_bytes(need, f"duration: {ex.duration:g} s at control_period = {T:g} s gives {samples:.3g} "
                            f"samples, whose log and sensor-noise tables", "a shorter duration or a longer "
                            "control_period")
        except ValueError as exc:
            raise ExperimentError(f"{source}: {exc}") from None
        run = Measured(run, T, samples, sd_q, sd_qd, m.encoder_counts,
                       np.random.default_rng([ex.seed, STREAM_NOISE]))
    disturbance = _disturbance(ex.disturbances, plant, source)
    if disturbance is not None:
        run = Disturbed(run, disturbance, plant.voltage_gain)
    options: dict[str, Any] = {"t_final": ex.duration, "q0": q0, "qd0": qd0, "control_period": T,
                               "max_speed": ex.max_speed}
    if T is None:
        options.update({k: getattr(ex.integrator, k) for k in
                        ("method", "rtol", "atol", "output_period", "max_evaluations")})
    else:
        options["substeps"] = ex.integrator.substeps
    label = block.label or block.name
    return Built(experiment=ex, label=label, plant=plant, model=model, law=law, controller=run,
                 reference=reference, options=options, disturbance=disturbance, source_dir=source_dir, gains=gains,
                 design=design)


def resolved(built: Built, *, urdf: str | None = None) -> dict[str, Any]:
    """The experiment with every default written in: what rebuilds this run from its output folder.

    Parameters
    ----------
    built : Built
    urdf : str, optional
        Where the URDF now is, relative to the resolved file (the output
        folder keeps a copy).

    Returns
    -------
    dict
        Plain data; ``validate(resolved(b))`` gives the same run.
    """
    ex = built.experiment
    data = ex.model_dump(mode="json", exclude={"compare"})
    block = data["controller"]
    inner = built.gains.get("torque_controller")
    designed = getattr(type(built.law), "designs", ()) if block.get("robust_design") else ()
    for key, value in built.gains.items():
        if key != "torque_controller" and key not in designed:  # a design is redone, bit for bit
            block[key] = value
    if inner is not None:
        base = block.get("torque_controller") or {"name": inner["name"]}
        base.update(inner)
        base.setdefault("bandwidth", block["bandwidth"])
        base.setdefault("damping_ratio", block["damping_ratio"])
        base.setdefault("label", None)
        base.setdefault("torque_controller", None)
        block["torque_controller"] = base
    block["label"] = built.label
    if urdf is not None:
        data["robot"]["urdf"] = urdf
    return copy.deepcopy(data)
