"""The compare torque plot is scaled to the runs that stayed bounded (issue 19, item 6)."""

import numpy as np

import torquelab as tl
from torquelab.plot._effort import _PAD, OFF_SCALE_FACTOR

T = 201
PEAK = (10.0, 20.0)  # N m: the two bounded runs' peaks
BLOWN = 7e5  # N m: what the unstable run reached


def run(u, *, status=0):
    t = np.linspace(0.0, 2.0, u.shape[0])
    zeros = np.zeros_like(u)
    return tl.Result(t=t, q=zeros, qd=zeros, u=u, u_commanded=u, z=np.zeros((u.shape[0], 0)),
                     reference={"q": zeros, "qd": zeros, "qdd": zeros}, success=status == 0, status=status,
                     message="" if status == 0 else "blow-up")


def bounded(peak):
    s = np.sin(np.linspace(0.0, 6.0, T))
    return run(np.stack([peak * s, -0.5 * peak * s], axis=1))


def blown():
    u = np.zeros((T, 2))
    u[:150] = np.geomspace(1.0, BLOWN, 150)[:, None] * np.array([1.0, -1.0])
    u[150:] = np.nan  # the samples after the blow-up
    return run(u, status=1)


def lines_by_label(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def test_blown_up_run_is_off_scale_and_marked():
    runs = {"PD": bounded(PEAK[0]), "CT": bounded(PEAK[1]), "PID": blown()}
    fig = tl.plot.torques(runs)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 2
    for i, ax in enumerate(axes):
        lo, hi = ax.get_ylim()
        data = np.concatenate([runs[k].u[:, i] for k in ("PD", "CT")])
        span = data.max() - data.min()
        assert lo <= data.min() and hi >= data.max()  # the bounded runs are whole on the panel
        assert hi - lo <= span * (1 + 2 * _PAD) * (1 + 1e-9)  # and fill it: not flattened by the 7e5 N m run
        # a triangle in the blown run's colour on the edge it leaves by
        blown_color = lines_by_label(fig.axes[0])[next(lab for lab in lines_by_label(fig.axes[0])
                                                      if lab.startswith("PID"))].get_color()
        marks = [ln for ln in ax.get_lines() if ln.get_marker() in ("^", "v") and ln.get_color() == blown_color]
        assert len(marks) == 1
        y = marks[0].get_ydata()[0]
        assert y == (hi if i == 0 else lo)  # joint 1 blows up upward, joint 2 downward
    labels = [lab for lab in lines_by_label(fig.axes[0]) if lab.startswith("PID")]
    assert labels == [f"PID (failed: off scale, peak |u| {BLOWN:.2g} N m)"]


def test_no_rescaling_without_a_blow_up():
    # a failed run within OFF_SCALE_FACTOR of the bounded ones stays on scale, labelled as usual
    mild = bounded(0.9 * OFF_SCALE_FACTOR * PEAK[0])
    mild = run(mild.u, status=1)
    fig = tl.plot.torques({"PD": bounded(PEAK[0]), "PID": mild})
    ax = fig.axes[0]
    assert set(lines_by_label(ax)) >= {"PD", "PID"}
    assert ax.get_ylim()[1] >= mild.u[:, 0].max()
    assert not [ln for ln in ax.get_lines() if ln.get_marker() in ("^", "v")]


def test_all_failed_runs_keep_the_whole_scale():
    fig = tl.plot.torques({"a": blown(), "b": run(bounded(PEAK[0]).u, status=1)})
    assert fig.axes[0].get_ylim()[1] >= BLOWN  # nothing bounded to scale to: all is drawn
