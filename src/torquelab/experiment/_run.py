"""Running a built experiment and writing its output folder.

The folder holds, each file written atomically (a temp file, then a rename,
so no file is ever half-written)::

    experiment.yaml   the resolved experiment: every default written in
    result.npz        the Result (Result.save / Result.load)
    timeseries.parquet  Result.to_pandas(), plus the disturbance d_<joint> [N m]
                      (pandas.read_parquet reads it back, indexed by t)
    timeseries.csv    the same as text, for runs of at most CSV_MAX_SAMPLES
                      samples or when asked (a million samples take ~80 s)
    metrics.json      the metrics table
    *.png, *.gif      plots (and the animation with --animate)
    view3d.html       the arm in 3-D, animated (with the plots; also inside report.html)
    report.html       one self-contained page

``result.npz`` is the record of what was simulated: a run that failed or was
interrupted says so in its ``success``, ``status`` (5: interrupted) and
``message``, and so does ``metrics.json`` (``"complete": false``) and the
report.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
from typing import Any, Callable

import numpy as np
import yaml

from .._io import atomic_write
from ._build import Built, resolved
from ._rerun import copy_law_files
from ._wrappers import Monitor, StopRequest

__all__ = ["simulate_built", "metrics_rows", "summary_row", "failure_text", "lyapunov_trace", "write_run",
           "figures", "write_figures", "timeseries", "write_timeseries", "RESULT_FILE", "EXPERIMENT_FILE",
           "TIMESERIES_FILE", "CSV_FILE", "CSV_MAX_SAMPLES"]

RESULT_FILE = "result.npz"
EXPERIMENT_FILE = "experiment.yaml"
TIMESERIES_FILE = "timeseries.parquet"
CSV_FILE = "timeseries.csv"
#: runs of at most this many samples also get timeseries.csv by default (a CSV of 20,000 samples of a 6-joint arm
#: writes in about 2 s; of a million, 80 s)
CSV_MAX_SAMPLES = 20_000
_PROGRESS_STEPS = 200  # progress callbacks per run
_SETTLE_TOL = 0.02  # settling band: 2 % (analysis.settling_time's default)


def simulate_built(built: Built, *, stop: StopRequest | None = None,
                   progress: Callable[[float], None] | None = None, notice: Callable[[str], None] | None = None,
                   observe: Callable[[float, np.ndarray], None] | None = None):
    """Simulate a built experiment; a stop request ends it early, marked interrupted (status 5).

    Parameters
    ----------
    built : Built
        From :func:`torquelab.experiment.build`.
    stop : StopRequest, optional
        Set by a signal handler to end the run at its next control call.
    progress : callable, optional
        ``progress(t)`` with the simulated time [s], about 200 times a run.
    notice : callable, optional
        ``notice(text)``: a line for the user (the first compiled run after an
        install says that it compiles first).
    observe : callable, optional
        ``observe(t, q)``: the joint positions (n,) at each progress report
        (``torquelab run --live``).

    Returns
    -------
    Result
    """
    from ..analysis import with_likely_cause
    from ..sim import simulate

    stop = stop or StopRequest()
    law = Monitor(built.controller, stop, progress, built.options["t_final"] / _PROGRESS_STEPS, notice, observe)
    res = simulate(built.plant, law, built.reference, **built.options)
    if stop.at is None:  # the run says why an unstable sampled loop blew up or rang (analysis.likely_cause)
        if not hasattr(built.plant, "mass_matrix"):  # a flexible plant: the rigid loop analysis does not apply
            return res
        return with_likely_cause(res, controller=built.law, plant=built.plant)
    K = len(res.t)
    if K > 1 and not np.all(np.isfinite(res.u[-1])):
        K -= 1  # the sample where the stop answered NaN: nothing was applied there
    arrays = {f.name: getattr(res, f.name) for f in dataclasses.fields(res)}
    for name in ("t", "q", "qd", "u", "u_commanded", "z", "pose", "sigma_min"):  # a task run's tool log too
        if arrays.get(name) is not None:
            arrays[name] = arrays[name][:K]
    arrays["reference"] = {k: v[:K] for k, v in res.reference.items()}
    t_end = float(res.t[K - 1]) if K else 0.0
    arrays.update(success=False, status=5,
                  message=f"interrupted (Ctrl-C) at t = {stop.at:g} s; the samples up to t = {t_end:g} s are kept")
    return type(res)(**arrays)


def _fmt(x: float, spec: str = ".3g") -> str:
    return "nan" if x is None or not math.isfinite(x) else format(x, spec)


METRIC_COLUMNS = (("joint", ""), ("rms e", "rad"), ("max |e|", "rad"), ("final e", "rad"), ("settle", "s"),
                  ("overshoot", "rad"), ("peak |u|", "N m"), ("saturated", "%"))
# a task-space run's rows are the tool's position error [m] and orientation error [rad], each row says which
TASK_METRIC_COLUMNS = (("tool error", ""), ("rms e", "m | rad"), ("max |e|", "m | rad"), ("final e", "m | rad"),
                       ("settle", "s"), ("overshoot", "m | rad"), ("peak |u|", "N m"), ("saturated", "%"))


def metric_columns(result) -> list[str]:
    """The headers of :func:`metrics_rows` for this run, units included."""
    cols = TASK_METRIC_COLUMNS if result.reference_kind == "task" else METRIC_COLUMNS
    return [f"{c} [{u}]" if u else c for c, u in cols]


def metrics_rows(result) -> list[list[Any]]:
    """Per-joint metrics: joint, rms e, max |e|, final e [rad], settling time [s], overshoot [rad],
    peak |u| [N m], saturated [% of samples]; an empty list when there is nothing to measure.

    Parameters
    ----------
    result : Result
        A run with a joint reference.

    Returns
    -------
    list of list
        One row per joint, in the order of ``METRIC_COLUMNS``.
    """
    from ..analysis import tracking_metrics

    if len(result.t) == 0:
        return []
    if result.reference_kind == "task":
        return _task_rows(result)
    finite = np.all(np.isfinite(result.u), axis=1) & np.all(np.isfinite(result.q), axis=1)
    if not finite.all():  # a failed sample at the end: measure what came before
        K = int(np.argmin(finite))  # the first sample that is not finite
        if K == 0:
            return []
        result = _head(result, K)
    with np.errstate(invalid="ignore"):
        m = tracking_metrics(result, tolerance=_SETTLE_TOL)
    sat = 100 * result.saturation_fraction
    return [[name, float(m.rms_error[i]), float(m.max_error[i]), float(m.final_error[i]), float(m.settling_time[i]),
             float(m.overshoot[i]), float(m.peak_torque[i]), float(sat[i])]
            for i, name in enumerate(result.joint_names)]


def _task_rows(result) -> list[list[Any]]:
    """A task-space run: one row for the tool's position error [m], one for its orientation error [rad]."""
    finite = np.all(np.isfinite(result.q), axis=1)
    K = len(finite) if finite.all() else int(np.argmin(finite))
    if K == 0:
        return []
    peak = float(np.nanmax(np.abs(result.u[:K]))) if np.isfinite(result.u[:K]).any() else math.nan
    sat = float(100 * np.mean(np.any(result.saturated[:K], axis=1)))
    rows = []
    for label, err in (("position [m]", result.position_error[:K]), ("orientation [rad]", result.orientation_error[:K])):
        rows.append([label, float(np.sqrt(np.mean(err**2))), float(np.max(err)), float(err[-1]), math.nan, math.nan,
                     peak, sat])
    return rows


def _head(result, K: int):
    arrays = {f.name: getattr(result, f.name) for f in dataclasses.fields(result)}
    for name in ("t", "q", "qd", "u", "u_commanded", "z", "pose", "sigma_min"):  # a task run's tool log too
        if arrays.get(name) is not None:
            arrays[name] = arrays[name][:K]
    arrays["reference"] = {k: v[:K] for k, v in result.reference.items()}
    return type(result)(**arrays)


def summary_row(label: str, result) -> dict[str, Any]:
    """One line of a comparison: the worst joint of each metric (final e: the largest |e|, with its sign), and the
    status."""
    rows = metrics_rows(result)
    worst = {}
    for j, (name, _) in enumerate(METRIC_COLUMNS[1:], start=1):
        values = [r[j] for r in rows]
        size = abs if name == "final e" else (lambda v: v)
        worst[name] = (max(values, key=lambda v: -math.inf if not math.isfinite(v) else size(v))
                       if values else math.nan)
        if name == "settle" and any(not math.isfinite(v) for v in values):
            worst[name] = math.nan  # one joint not settled: the run did not settle
    return {"controller": label, "status": "ok" if result.success else f"failed ({result.status})", **worst}


def failure_text(built: Built | None, result) -> str | None:
    """Where and why a failed run stopped (None for a run that reached its end)."""
    from ..sim import STATUS

    if result.success:
        return None
    t_end = result.t[-1] if len(result.t) else 0.0
    planned = f" of {built.options['t_final']:g} s" if built is not None else ""
    text = (f"The run stopped at t = {t_end:g} s{planned} "
            f"(status {result.status}: {STATUS.get(result.status, 'unknown')}). {result.message}")
    if built is None:
        return text
    return text


def pd_offset_text(built: Built, result) -> str | None:
    """The gravity offset independent-joint PD is predicted to settle at, beside the simulated one, or None.

    For a ``PD`` law whose joint reference ends at rest: the rest point of
    ``Kp e = -g(q_des + e)`` (``analysis.pd_equilibrium`` on the plant, e = q - q_des),
    as ``torquelab demo`` prints it. None for other laws, moving references or
    a prediction that does not converge.
    """
    from ..analysis import pd_equilibrium
    from ..control import PD

    law = built.law
    if type(law) is not PD or result.reference_kind != "joint" or len(result.t) == 0 \
            or result.q_motor is not None:  # the rigid offset formula is not a flexible plant's
        return None
    q_des, qd_des = result.q_des[-1], result.qd_des[-1]
    if not (np.all(np.isfinite(q_des)) and np.all(qd_des == 0.0)):
        return None
    try:
        eq = pd_equilibrium(built.plant, law.parameters(built.plant.n)[0], q_des)
    except ValueError:
        return None
    if not eq.converged:
        return None
    fmt = lambda v: "[" + ", ".join(f"{x: .3e}" for x in v) + "]"  # noqa: E731
    text = f"PD gravity offset predicted by Kp e = -g(q_des + e): e = {fmt(eq.offset)} rad"
    if np.all(np.isfinite(result.q[-1])):
        text += f"; simulated final e = {fmt(result.q[-1] - q_des)} rad"
    return text + ("" if eq.stable else " (that rest point is not stable: Kp + dg/dq is not positive definite)")


def lyapunov_trace(built: Built, result):
    """(LyapunovTrace, units) of the law's Lyapunov function along the run, or None where there is none."""
    finite = np.all(np.isfinite(result.q), axis=1) & np.all(np.isfinite(result.qd), axis=1)
    if len(result.t) < 2 or not finite.all():
        return None
    method = getattr(built.law, "lyapunov", None)  # what the law declares
    if result.q_motor is not None:  # a rigid law's Lyapunov function says nothing about a flexible plant
        return None
    return method(result, built.plant) if callable(method) else None


def figures(runs: dict[str, Any]) -> list[tuple[str, str, Any]]:
    """(file name, caption, Figure) for every plot that applies to these runs."""
    from .. import plot

    first = next(iter(runs.values()))
    out = []
    if first.reference_kind == "joint":
        out.append(("tracking.png", "Joint positions with the reference, and the error e = q - q_des",
                    plot.tracking(runs)))
    else:
        label, res = next(iter(runs.items()))
        out.append(("task_path.png", f"The tool's path in 3-D beside the reference ({label})", plot.task_path(res)))
        out.append(("task_errors.png", f"Position and orientation error of the tool ({label})", plot.task_errors(res)))
    out.append(("torques.png", "Joint torques applied and commanded; the plant's limits dotted, saturation "
                "shaded", plot.torques(runs)))
    if first.voltage_gain is not None:
        out.append(("voltages.png", "Motor voltages applied and commanded; the voltage limits dotted",
                    plot.voltages(runs)))
    return out


def _figure_bytes(fig, dpi: int = 90) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def write_figures(folder: str, items: list[tuple[str, str, Any]]) -> list[tuple[str, str, bytes]]:
    """Save each figure as PNG in ``folder``; returns (name, caption, png bytes)."""
    written = []
    for name, caption, fig in items:
        data = _figure_bytes(fig)
        atomic_write(os.path.join(folder, name), lambda fh, d=data: fh.write(d))
        written.append((name, caption, data))
    return written


def _dump_yaml(data: dict) -> bytes:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True).encode()


def timeseries(built: Built | None, result):
    """The run's time series: ``Result.to_pandas()`` plus the disturbance ``d_<joint>`` [N m] where there is one.

    Parameters
    ----------
    built : Built or None
        What ran (its disturbance); None for a bare Result.
    result : Result

    Returns
    -------
    pandas.DataFrame
        Indexed by t [s].
    """
    frame = result.to_pandas()
    if built is not None and built.disturbance is not None:
        d = built.disturbance.sample(result.t)
        for i, j in enumerate(result.joint_names):
            frame[f"d_{j}"] = d[:, i]
    return frame


def write_timeseries(folder: str, built: Built | None, result, *, csv: bool | None = None) -> list[str]:
    """Write ``timeseries.parquet`` (and ``timeseries.csv``) into ``folder``; returns the names written.

    Parquet (zstd, a million samples of a 6-joint arm in about 2 s) always;
    CSV (text: ~80 s for the same run) only when asked, or by default when the
    run has at most :data:`CSV_MAX_SAMPLES` samples. ``pandas.read_parquet``
    reads it back as ``timeseries(built, result)``, indexed by t, to the bit.

    Parameters
    ----------
    folder : str
        Existing folder.
    built : Built or None
        What ran; None for a bare Result.
    result : Result
    csv : bool or None
        True: write the CSV too; False: never; None: when the run is small.

    Returns
    -------
    list of str
    """
    frame = timeseries(built, result)
    atomic_write(os.path.join(folder, TIMESERIES_FILE),
                 lambda fh: frame.to_parquet(fh, engine="pyarrow", compression="zstd"))
    names = [TIMESERIES_FILE]
    if csv or (csv is None and len(frame) <= CSV_MAX_SAMPLES):
        atomic_write(os.path.join(folder, CSV_FILE), lambda fh: fh.write(frame.to_csv().encode()))
        names.append(CSV_FILE)
    return names


def write_run(folder: str, built: Built | None, result, *, animate: bool = False, report: bool = True,
              plots: bool = True, robot=None, csv: bool | None = None,
              notice: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Write one run's output folder (see the module docstring).

    Parameters
    ----------
    folder : str
        Created if missing.
    built : Built or None
        What ran; None for a bare Result file (``torquelab show``): then no
        experiment is written, and the Lyapunov plot is left out.
    result : Result
        What it gave.
    animate : bool
        Also write ``animation.gif``.
    report : bool
        Write ``report.html``.
    plots : bool
        Write the PNG plots and ``view3d.html`` (and put them in the report); False is quicker.
    robot : Robot, optional
        The plant, for the animation when ``built`` is None (default: rebuilt
        from ``result.spec``).
    csv : bool or None
        ``timeseries.csv`` besides ``timeseries.parquet``: True always, False
        never, None (default) for runs of at most :data:`CSV_MAX_SAMPLES`.
    notice : callable, optional
        ``notice(text)``: a line for the user, at once, saying what is
        written (for runs of more than :data:`CSV_MAX_SAMPLES` samples, or
        interrupted ones, which take seconds).

    Returns
    -------
    dict
        ``{"metrics": rows, "complete": bool, "failure": text or None, "files": [...],
        "pd_offset": text or None}`` (:func:`pd_offset_text`).
    """
    from .. import plot
    from ._report import run_report

    os.makedirs(folder, exist_ok=True)
    if notice is not None and (len(result.t) > CSV_MAX_SAMPLES or result.status == 5):
        with_csv = csv or (csv is None and len(result.t) <= CSV_MAX_SAMPLES)
        what = "result.npz, timeseries.parquet" + (", timeseries.csv" if with_csv else "") + (", plots" if plots else "")
        notice(f"writing {len(result.t):,} samples ({what}, report.html) to {folder}/ ...")
    files = []
    text = b""
    label = built.label if built is not None else "run"
    if built is not None:
        urdf = None
        if built.experiment.robot.urdf is not None:
            src = os.path.join(built.source_dir, built.experiment.robot.urdf)
            urdf = "robot.urdf"
            from .._io import read_regular
            from ..robot._urdf import MAX_URDF_BYTES

            data = read_regular(src, MAX_URDF_BYTES, "URDF file")  # as from_urdf read it: capped, no pipe
            atomic_write(os.path.join(folder, urdf), lambda fh: fh.write(data))
            files.append(urdf)
        files += copy_law_files(built, folder)  # a law of the user's beside the experiment: beside its copy too
        text = _dump_yaml(resolved(built, urdf=urdf))
        atomic_write(os.path.join(folder, EXPERIMENT_FILE), lambda fh: fh.write(text))
        files.append(EXPERIMENT_FILE)
        robot = built.plant
    elif result.spec is not None:
        text = json.dumps(result.spec, indent=1).encode()
    result.save(os.path.join(folder, RESULT_FILE))
    files.append(RESULT_FILE)
    files += write_timeseries(folder, built, result, csv=csv)
    rows = metrics_rows(result)
    failure = failure_text(built, result)
    items = figures({label: result}) if plots else []
    trace = lyapunov_trace(built, result) if built is not None and plots else None
    if trace is not None:
        items.append(("lyapunov.png", f"Lyapunov function: {trace[0].name}",
                      plot.lyapunov({label: trace[0]}, units=trace[1])))
    if result.z.shape[1] and plots:
        units = getattr(built.law, "state_units", None) if built is not None else None  # the law's own
        items.append(("controller_state.png", "Controller state z, named by the law: integrals of e, "
                      "parameter estimates", plot.controller_state({label: result}, units=units)))
    images = write_figures(folder, items)
    files += [name for name, _, _ in images]
    gif = None
    if animate and len(result.t) > 1:
        if robot is None:
            if result.spec is None:
                raise ValueError("--animate: this Result has no spec to rebuild its robot from")
            from ..robot import Robot

            robot = Robot.from_spec(result.spec["robot"])
        robot = getattr(robot, "links", robot)  # a flexible arm is drawn by its links
        plot.animate(result, robot, os.path.join(folder, "animation.gif"))
        with open(os.path.join(folder, "animation.gif"), "rb") as fh:
            gif = fh.read()
        files.append("animation.gif")
    view = None
    if plots:
        from ._view import VIEW_FILE, write_view

        view = write_view(folder, {label: result}, {label: robot} if robot is not None else None)
        if view is not None:
            files.append(VIEW_FILE)
    name = (built.experiment.name if built is not None else None) or "run"
    offset = pd_offset_text(built, result) if built is not None else None
    info = {"name": name, "controller": label, "complete": bool(result.success),
            "status": result.status, "message": result.message, "failure": failure,
            "columns": metric_columns(result), "metrics": rows, "pd_offset": offset}
    blob = json.dumps(info, indent=1, allow_nan=True).encode()
    atomic_write(os.path.join(folder, "metrics.json"), lambda fh: fh.write(blob))
    files.append("metrics.json")
    if report:
        description = built.experiment.description if built is not None else ""
        page = run_report(name, description, result, rows, failure, images, gif, text.decode(),
                          notes=[offset] if offset else [], view=view)
        atomic_write(os.path.join(folder, "report.html"), lambda fh: fh.write(page.encode()))
        files.append("report.html")
    from .._outputs import record

    record(folder, files)  # what this run owns in the folder: --overwrite later removes exactly these
    return {"metrics": rows, "complete": bool(result.success), "failure": failure, "files": files, "pd_offset": offset}
