"""The experiment file's schema (pydantic v2): every field, its type, default and unit.

The file is YAML, read with a safe loader (no tags, no aliases, no duplicate
keys; see :mod:`torquelab.experiment._yaml`). Every block rejects fields it
does not know. A field's ``description`` ends with its unit in brackets
(``[s]``, ``[rad]``, ``[-]`` for none); ``docs/experiments.md`` is generated
from these descriptions (``torquelab.experiment.schema_markdown``).

Values that depend on the robot (the length of a joint vector, a pose name,
a controller's gains) are checked when the experiment is built, with the same
field path in the message.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationInfo, model_validator

from .._validation import close_match
from ..sim._fast import MAX_SUBSTEPS
from ._sweep import SweepBlock

__all__ = [
    "Experiment", "RobotBlock", "ActuatorBlock", "PayloadBlock", "ElasticityBlock", "ModelBlock", "InitialBlock",
    "ControllerBlock", "RobustDesignBlock",
    "IntegratorBlock", "MeasurementBlock", "REFERENCE_BLOCKS", "DISTURBANCE_BLOCKS", "METHODS",
]

METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


def _joint_value(value: Any) -> Any:
    """A number, a list of numbers or a pose name (the robot checks the length and the name later)."""
    if isinstance(value, bool):
        raise ValueError(f"expected a number, a list of numbers or a pose name, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        return value
    if isinstance(value, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return [float(v) for v in value]
    raise ValueError(f"expected a number, a list of numbers or a pose name, got {value!r:.60}")


def _number_list(value: Any) -> Any:
    if isinstance(value, bool) or not (isinstance(value, (int, float)) or (
            isinstance(value, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value))):
        raise ValueError(f"expected a number or a list of numbers, got {value!r:.60}")
    return float(value) if isinstance(value, (int, float)) else [float(v) for v in value]


#: One value per joint: a number (every joint), a list of n numbers, or the name of one of the robot's poses.
JointValue = Annotated[Any, BeforeValidator(_joint_value)]
#: A number (every joint) or a list of n numbers.
Numbers = Annotated[Any, BeforeValidator(_number_list)]


class _Block(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_default=True)


def _positive(**kw):
    return Field(gt=0, **kw)


class ActuatorBlock(_Block):
    """A DC motor with a gear on one joint (``torquelab.Actuator``)."""

    J_m: float = Field(ge=0, description="rotor inertia, motor side [kg m^2]")
    B_m: float = Field(ge=0, description="motor viscous friction, motor side [N m s/rad]")
    K_m: float = _positive(description="torque constant [N m/A]")
    K_b: float = Field(ge=0, description="back-emf constant [V s/rad]")
    R: float = _positive(description="armature resistance [ohm]")
    r: float = Field(description="gear ratio theta_m / q, never 0 [-]")
    V_max: float | None = Field(None, gt=0, description="amplifier voltage limit, null for none [V]")
    i_max: float | None = Field(None, gt=0, description="current limit, null for none [A]")
    tau_max: float | None = Field(None, gt=0, description="joint torque limit, null for none [N m]")


class PayloadBlock(_Block):
    """A rigid object the plant carries, fixed to a frame (``Robot.with_payload``)."""

    mass: float = Field(ge=0, description="its mass [kg]")
    com: list[float] = Field([0.0, 0.0, 0.0], min_length=3, max_length=3,
                             description="its centre of mass in the frame [m]")
    inertia: list[float] | None = Field(None, min_length=3, max_length=3, description="principal moments "
                                        "about its centre of mass along the frame's axes; null: a point mass "
                                        "[kg m^2]")
    frame: str | None = Field(None, description="one of the robot's frames; null: the tool frame [-]")


class ElasticityBlock(_Block):
    """Elastic joints: Spong's reduced flexible-joint model (``Robot.with_elasticity``)."""

    stiffness: Numbers = Field(description="joint stiffness K, > 0 and finite: one number for every joint or "
                              "one per joint [N m/rad]")
    damping: Numbers = Field(0.0, description="spring damping D, >= 0 [N m s/rad]")
    motor_inertia: Numbers | None = Field(None, description="reflected rotor inertia J = r^2 J_m, > 0; null: the "
                                         "actuators' (required without actuators) [kg m^2]")
    motor_damping: Numbers | None = Field(None, description="reflected motor damping, >= 0; null: the actuators' "
                                         "(0 without) [N m s/rad]")
    measured: Literal["link", "motor"] = Field("link", description="the angle a rigid-model law is given: "
                                                "after the gear (link) or on the motor shaft (motor); a "
                                                "flexible-joint law (FlexibleFeedbackLinearization) gets the "
                                                "full state [-]")


class RobotBlock(_Block):
    """The plant: a built-in robot or a URDF file, with its options and actuators."""

    name: str | None = Field(None, description="a built-in robot (`torquelab robots` lists them); "
                             "give name or urdf, not both [-]")
    urdf: str | None = Field(None, description="path of a URDF file, relative to the experiment file [-]")
    options: dict[str, Any] = Field(default_factory=dict, description="the builder's options, e.g. "
                                    "`{actuators: true}` for planar2 or `{limits: false}` for panda [-]")
    actuators: list[ActuatorBlock] | None = Field(None, description="motors and gears replacing the robot's: "
                                                  "one per joint, or one for every joint; null keeps the robot's [-]")
    payload: PayloadBlock | None = Field(None, description="an object the plant carries; the controller's "
                                         "model leaves it out unless model.payload_known [-]")
    elasticity: ElasticityBlock | None = Field(None, description="elastic joints (a flexible-joint plant); "
                                               "rigid-model laws get the rigid arm it tends to as K grows, "
                                               "a flexible-joint law the flexible model; null: rigid [-]")

    @model_validator(mode="after")
    def _one_source(self):
        if (self.name is None) == (self.urdf is None):
            raise ValueError("expected exactly one of robot.name (a built-in robot) and robot.urdf (a file)")
        return self


class ModelBlock(_Block):
    """The controller's own model of the robot (plant mismatch); the defaults give the exact plant.

    Applied in this order to the robot as built (without its payload unless
    ``payload_known``): the random perturbation, then the mass scale and error.
    """

    payload_known: bool = Field(False, description="the model includes robot.payload (otherwise the "
                                "payload is unmodelled) [-]")
    perturbation: float = Field(0.0, ge=0, lt=1, description="Robot.perturbed: every mass, centre-of-mass "
                                "coordinate and principal second moment off by a factor 1 + U(-x, x), drawn "
                                "from seed [-]")
    perturb: Literal["inertial", "all"] = Field("inertial", description="what the perturbation touches: the "
                                                "rigid bodies, or friction and rotor inertia too [-]")

    mass_scale: float = Field(1.0, gt=0, description="every link's mass and inertia multiplied by this "
                              "(centres of mass kept) [-]")
    mass_error: float = Field(0.0, ge=0, lt=1, description="relative error: link k's mass and inertia "
                              "multiplied by 1 + e_k, e_k uniform in [-mass_error, mass_error], drawn from seed [-]")


class InitialBlock(_Block):
    """The state the run starts from."""

    q: JointValue = Field(0.0, description="initial joint positions: a number, n numbers or a pose name "
                          "(robot.poses) [rad or m]")
    qd: JointValue = Field(0.0, description="initial joint velocities [rad/s or m/s]")


class RobustDesignBlock(_Block):
    """rho and epsilon of a robust law designed from an uncertainty set around the controller's model.

    ``torquelab.control.design_robust_inverse_dynamics`` / ``design_passivity_robust``
    on the set ``UncertaintySet.relative(model, relative, per=, which=)``, with an
    unknown payload range added when ``payload_mass`` is given; the designed
    rho and epsilon are printed and the run's experiment.yaml keeps this block
    (the design is deterministic, so a rerun designs the same law).
    """

    relative: float = Field(0.0, ge=0, lt=1, description="each parameter (or each link, per: link) within "
                            "1 +- relative of the model's [-]")
    per: Literal["parameter", "link"] = Field("link", description="one error per parameter, or one scale per "
                                              "link's mass distribution (always physical) [-]")
    which: Literal["inertial", "all"] = Field("inertial", description="the rigid bodies, or friction and rotor "
                                              "inertia too [-]")
    payload_mass: list[float] | None = Field(None, min_length=2, max_length=2, description="an unknown "
                                             "payload's mass range [m_lo, m_hi] at the tool frame; null for none "
                                             "[kg]")
    payload_com: list[float] = Field([0.0, 0.0, 0.0], min_length=3, max_length=3, description="that payload's "
                                     "centre of mass in the tool frame [m]")
    error_bound: float = Field(gt=0, description="the bound wanted on |e| (robust inverse dynamics: on "
                               "|[e; edot]|) from a start on the reference [rad]")
    samples: int = Field(400, ge=2, le=100_000, description="reference times the design samples [-]")


class ControllerBlock(BaseModel):
    """A control law by name, with its constructor's arguments as further fields (gains).

    Any argument left out gets the documented default for the robot (see
    ``torquelab.experiment.default_gains``), from ``bandwidth`` and
    ``damping_ratio`` and the controller's model at the initial pose.
    """

    model_config = ConfigDict(extra="allow", strict=True, allow_inf_nan=False, validate_default=True)

    name: str = Field(description="a control law: built in (`torquelab controllers` lists them), an installed "
                      "package's (entry point group `torquelab.controllers`), or `module:Class` of your own, from "
                      "`module.py` beside the experiment or on the Python path (imported: it runs that code) [-]")
    label: str | None = Field(None, description="its name in tables and plots; default the law's name [-]")
    bandwidth: float = Field(10.0, gt=0, description="closed-loop natural frequency the default gains aim "
                             "at [rad/s]")
    damping_ratio: float = Field(1.0, gt=0, description="damping ratio the default gains aim at [-]")
    torque_controller: "ControllerBlock | None" = Field(None, description="VoltageDrive only: the torque law "
                                                        "it turns into voltages; default PDGravity [-]")
    robust_design: RobustDesignBlock | None = Field(None, description="design the law's robust gains (rho, "
                                                    "epsilon) from an uncertainty set instead of giving them: "
                                                    "RobustInverseDynamics and PassivityBasedRobust [-]")

    @model_validator(mode="after")
    def _parameters(self, info: ValidationInfo):
        from .._spec import jsonable
        from .._validation import check_plain_name
        from ..control import find_law

        if self.label is not None:
            check_plain_name(self.label, "label")
        # the experiment's folder (validate's context): module:Class finds module.py there
        folder = (info.context or {}).get("folder") if isinstance(info.context, dict) else None
        cls = find_law(self.name, folder=folder)
        allowed = _law_parameters(cls)
        if self.robust_design is not None:
            designed = getattr(cls, "designs", ())
            if not designed:
                from ..control import available

                able = [k for k, c in available().items() if getattr(c, "designs", ())]
                raise ValueError(f"robust_design: {self.name} has no design from an uncertainty set (laws that do: "
                                 f"{', '.join(able)})")
            clash = [k for k in designed if k in (self.model_extra or {})]
            if clash:
                raise ValueError(f"{clash[0]}: give it or robust_design, not both (robust_design designs "
                                 f"{', '.join(designed)})")
        for key, value in (self.model_extra or {}).items():
            if key not in allowed:
                expected = ", ".join(allowed) or "none"
                fields = [f for f in type(self).model_fields if f not in allowed]
                raise ValueError(f"{key}: neither a field of the controller block ({', '.join(fields)}) nor a "
                                 f"parameter of {self.name} ({expected}){close_match(key, [*fields, *allowed])}")
            try:
                jsonable(value)
            except TypeError:
                raise ValueError(f"{key}: expected plain numbers, lists or strings, got {value!r:.60}") from None
        if self.torque_controller is not None and self.name != "VoltageDrive":
            raise ValueError(f"torque_controller: only VoltageDrive takes an inner torque law, not {self.name}")
        return self

    @property
    def parameters(self) -> dict[str, Any]:
        """The law's constructor arguments given in the file."""
        return dict(self.model_extra or {})


#: Constructor arguments the experiment supplies itself (not set in the file).
BUILT_ARGUMENTS = ("model", "actuators", "torque_controller")


def _law_parameters(cls) -> list[str]:
    import inspect

    names = []
    for p in list(inspect.signature(cls.__init__).parameters.values())[1:]:
        if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD) and p.name not in BUILT_ARGUMENTS:
            names.append(p.name)
    return names


# ------------------------------------------------------------------ references
class SetpointRef(_Block):
    """Regulation to a constant q_des."""

    kind: Literal["setpoint"] = Field(description="a constant target [-]")
    q: JointValue = Field(description="the target q_des: n numbers or a pose name [rad or m]")


class _PointToPoint(_Block):
    q_start: JointValue | None = Field(None, description="start; default initial.q [rad or m]")
    q_end: JointValue = Field(description="end: n numbers or a pose name [rad or m]")
    duration: float = Field(gt=0, description="time of the move; held at q_end after it [s]")


class CubicRef(_PointToPoint):
    """A cubic polynomial from q_start to q_end, at rest at both ends."""

    kind: Literal["cubic"] = Field(description="cubic polynomial [-]")


class QuinticRef(_PointToPoint):
    """A quintic polynomial, at rest with zero acceleration at both ends."""

    kind: Literal["quintic"] = Field(description="quintic polynomial [-]")


class MinimumJerkRef(_PointToPoint):
    """The minimum-jerk quintic."""

    kind: Literal["minimum_jerk"] = Field(description="minimum-jerk quintic [-]")


class TrapezoidalRef(_Block):
    """A trapezoidal velocity profile (LSPB) within velocity and acceleration limits."""

    kind: Literal["trapezoidal"] = Field(description="linear segments with parabolic blends [-]")
    q_start: JointValue | None = Field(None, description="start; default initial.q [rad or m]")
    q_end: JointValue = Field(description="end [rad or m]")
    qd_max: Numbers = Field(description="velocity limit per joint, > 0 [rad/s or m/s]")
    qdd_max: Numbers = Field(description="acceleration limit per joint, > 0 [rad/s^2 or m/s^2]")
    duration: float | None = Field(None, gt=0, description="time of the move; null: the shortest the "
                                   "limits allow [s]")


class ViaPointsRef(_Block):
    """A clamped cubic spline through via points (C2)."""

    kind: Literal["via_points"] = Field(description="cubic spline through via points [-]")
    points: list[JointValue] = Field(min_length=2, description="the m >= 2 via points, each n numbers or a "
                                     "pose name [rad or m]")
    times: list[float] = Field(min_length=2, description="when each point is reached, increasing [s]")


class SinusoidRef(_Block):
    """``q_j(t) = offset_j + amplitude_j sin(2 pi frequency_j t + phase_j)``."""

    kind: Literal["sinusoid"] = Field(description="periodic reference [-]")
    amplitude: Numbers = Field(description="amplitude per joint [rad or m]")
    frequency: Numbers = Field(description="frequency per joint, > 0 [Hz]")
    offset: JointValue | None = Field(None, description="mean position; default initial.q [rad or m]")
    phase: Numbers = Field(0.0, description="phase at t = 0 [rad]")


class CircleRef(_Block):
    """A circle for the tool (task-space laws): through the tool's position at initial.q, orientation held."""

    kind: Literal["circle"] = Field(description="task-space circle at constant speed [-]")
    radius: float = Field(gt=0, description="radius [m]")
    period: float = Field(gt=0, description="time of one turn [s]")
    normal: Numbers = Field([0.0, 0.0, 1.0], description="normal of the circle's plane, world frame; the motion is "
                            "counter-clockwise about it [-]")
    start_on_path: bool = Field(True, description="when initial.qd is left at 0, start at the circle's speed "
                                "(qd0 = J^+ v(0)) instead of at rest [-]")


class LineRef(_Block):
    """A straight line and an orientation geodesic (task-space laws), from the tool's pose at initial.q."""

    kind: Literal["line"] = Field(description="task-space line, rest to rest [-]")
    offset: Numbers = Field(description="end position minus start position, world frame [m]")
    rotation: Numbers = Field([0.0, 0.0, 0.0], description="end orientation as a rotation vector applied to the "
                              "start's, world frame (axis times angle) [rad]")
    duration: float = Field(gt=0, description="time of the move; held at the end after it [s]")


REFERENCE_BLOCKS = (SetpointRef, CubicRef, QuinticRef, MinimumJerkRef, TrapezoidalRef, ViaPointsRef, SinusoidRef,
                    CircleRef, LineRef)
Reference = Annotated[Union[REFERENCE_BLOCKS], Field(discriminator="kind")]  # type: ignore[valid-type]


# ------------------------------------------------------------------ disturbances
class ConstantDisturbance(_Block):
    """d(t) = torque."""

    kind: Literal["constant"] = Field(description="constant joint torque [-]")
    torque: Numbers = Field(description="per joint [N m]")


class StepDisturbance(_Block):
    """d(t) = torque for time <= t < end, else 0."""

    kind: Literal["step"] = Field(description="a step (or a pulse, with end) [-]")
    torque: Numbers = Field(description="per joint [N m]")
    time: float = Field(ge=0, description="when it starts [s]")
    end: float | None = Field(None, description="when it stops; null: never [s]")

    @model_validator(mode="after")
    def _order(self):
        if self.end is not None and self.end <= self.time:
            raise ValueError(f"end: expected a time after time = {self.time}, got {self.end}")
        return self


class SinusoidDisturbance(_Block):
    """d(t) = amplitude sin(2 pi frequency t + phase)."""

    kind: Literal["sinusoid"] = Field(description="sinusoidal joint torque [-]")
    amplitude: Numbers = Field(description="per joint [N m]")
    frequency: Numbers = Field(description="per joint, > 0 [Hz]")
    phase: Numbers = Field(0.0, description="at t = 0 [rad]")


DISTURBANCE_BLOCKS = (ConstantDisturbance, StepDisturbance, SinusoidDisturbance)
Disturbance = Annotated[Union[DISTURBANCE_BLOCKS], Field(discriminator="kind")]  # type: ignore[valid-type]


class IntegratorBlock(_Block):
    """How the plant is integrated; the options of the other mode must stay null."""

    substeps: int | None = Field(None, ge=1, le=MAX_SUBSTEPS, description="sampled runs: RK4 steps per control period, "
                                 "at most 10,000 (torquelab.sim.MAX_SUBSTEPS); default 1 [-]")
    method: Literal[METHODS] | None = Field(None, description="continuous runs: the solve_ivp method; "  # type: ignore[valid-type]
                                            "default RK45 [-]")
    rtol: float | None = Field(None, gt=0, description="continuous runs: relative tolerance; default 1e-8 [-]")
    atol: float | None = Field(None, gt=0, description="continuous runs: absolute tolerance; default 1e-10 "
                               "[rad, rad/s]")
    output_period: float | None = Field(None, gt=0, description="continuous runs: spacing of the logged "
                                        "samples; default duration / 1000 [s]")
    max_evaluations: int | None = Field(None, ge=1, description="continuous runs: derivative evaluations "
                                        "before giving up; default 2000000 [-]")


class MeasurementBlock(_Block):
    """What the law sees: q and qd with noise and encoder quantisation (sampled runs only)."""

    q_noise: Numbers = Field(0.0, description="standard deviation of white Gaussian noise on q, per sample, "
                             "drawn from seed [rad or m]")
    qd_noise: Numbers = Field(0.0, description="standard deviation of the noise on qd [rad/s or m/s]")
    encoder_counts: int | None = Field(None, ge=1, description="counts per joint revolution: q is rounded to "
                                       "multiples of 2 pi / N, qd to multiples of 2 pi / (N T), the "
                                       "resolution of a one-period count difference; null: no quantisation "
                                       "[counts/rev]")


class Experiment(_Block):
    """One experiment: a robot, a controller with its own model, a reference, and how to run it."""

    name: str | None = Field(None, description="its name in reports; default the file's stem [-]")
    description: str = Field("", description="free text shown in the report [-]")
    seed: int = Field(0, ge=0, description="seeds every random draw (model error, noise): the same seed "
                      "gives bit-identical results [-]")
    robot: RobotBlock = Field(description="the plant [-]")
    model: ModelBlock = Field(default_factory=ModelBlock, description="the controller's model of the plant [-]")
    initial: InitialBlock = Field(default_factory=InitialBlock, description="the initial state [-]")
    controller: ControllerBlock = Field(description="the control law [-]")
    compare: list[ControllerBlock] | None = Field(None, description="`torquelab compare`: the laws to run the "
                                                  "same experiment under; default [controller] [-]")
    reference: Reference = Field(description="what the law tracks; `kind` selects one of the reference "
                                 "blocks below [-]")
    duration: float = Field(gt=0, description="simulated time [s]")
    control_period: float | None = Field(0.001, gt=0, description="sampling period of the digital law "
                                         "(zero-order hold); null: a continuous-time law [s]")
    integrator: IntegratorBlock = Field(default_factory=IntegratorBlock, description="integration options [-]")
    max_speed: float = Field(1000.0, gt=0, description="a joint speed above this counts as a blow-up [rad/s]")
    disturbances: list[Disturbance] = Field(default_factory=list, description="joint torques added to the "
                                            "law's output, summed; `kind` selects a block below [-]")
    measurement: MeasurementBlock = Field(default_factory=MeasurementBlock, description="sensor model [-]")
    sweep: SweepBlock | None = Field(None, description="`torquelab sweep`: many runs of this experiment, "
                                     "grids and random draws over its fields (docs/sweeps.md); "
                                     "`run` ignores it [-]")

    @model_validator(mode="after")
    def _modes(self):
        from .._validation import check_plain_name

        if self.name is not None:
            check_plain_name(self.name, "name")
        continuous = ("method", "rtol", "atol", "output_period", "max_evaluations")
        given = self.integrator
        if self.control_period is None:
            if given.substeps is not None:
                raise ValueError("integrator.substeps: only for sampled runs (control_period > 0)")
            m = self.measurement
            if m.encoder_counts is not None or m.q_noise != 0.0 or m.qd_noise != 0.0:
                raise ValueError("measurement: noise and quantisation are per sample: give a control_period")
            defaults = {"method": "RK45", "rtol": 1e-8, "atol": 1e-10, "output_period": self.duration / 1000,
                        "max_evaluations": 2_000_000}
            for key, value in defaults.items():
                if getattr(given, key) is None:
                    object.__setattr__(given, key, value)
        else:
            for key in continuous:
                if getattr(given, key) is not None:
                    raise ValueError(f"integrator.{key}: only for continuous runs (control_period: null)")
            if given.substeps is None:
                object.__setattr__(given, "substeps", 1)
        return self


ControllerBlock.model_rebuild()
