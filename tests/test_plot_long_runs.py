"""Long runs are drawn as a min/max envelope: the same extremes per bin, the first and last sample, NaN gaps."""

import numpy as np

import torquelab as tl
from torquelab.plot._style import MAX_DRAWN, thin


def test_a_short_line_is_drawn_as_it_is():
    t = np.arange(MAX_DRAWN) * 1e-3
    y = np.sin(t)
    tt, yy = thin(t, y)
    assert tt is t and yy is y


def test_a_long_line_keeps_each_bins_extremes_in_time_order():
    rng = np.random.default_rng(0)
    N = 1_000_003  # not a multiple of the bin size: the tail is kept whole
    t = np.arange(N) * 1e-3
    y = np.cumsum(rng.standard_normal(N))
    y[500_000] = 1e6  # a spike the envelope must not lose
    tt, yy = thin(t, y)
    assert len(tt) <= MAX_DRAWN + N // (MAX_DRAWN // 2) + 2
    assert np.all(np.diff(tt) > 0) and tt[0] == t[0] and tt[-1] == t[-1]
    assert yy.max() == y.max() and yy.min() == y.min()
    assert np.array_equal(yy, y[np.searchsorted(t, tt)])  # samples of the line, not new values
    # every bin's min and max are among the kept samples
    m = -(-N // (MAX_DRAWN // 2))
    for b in rng.integers(0, N // m, 50):
        seg = y[b * m:(b + 1) * m]
        kept = yy[(tt >= t[b * m]) & (tt <= t[(b + 1) * m - 1])]
        assert seg.max() in kept and seg.min() in kept


def test_a_nan_stretch_stays_a_gap():
    N = 200_000
    t = np.arange(N) * 1e-3
    y = np.ones(N)
    y[100_000:120_000] = np.nan
    tt, yy = thin(t, y)
    gap = (tt > 100.5) & (tt < 119.5)
    assert gap.any() and np.all(np.isnan(yy[gap]))
    assert np.all(yy[tt < 99.9] == 1.0)


def test_a_figure_of_a_million_samples_draws_a_thinned_line():
    r = tl.robots.load("planar2")
    res = tl.simulate(r, tl.control.PD(50, 10), tl.trajectory.Setpoint([0.2, 0.1]), t_final=0.05, q0=[0, 0])
    N = 1_000_001
    arrays = {k: np.resize(getattr(res, k), (N,) + getattr(res, k).shape[1:]) for k in ("q", "qd", "u", "u_commanded")}
    long = tl.Result(**{**{f: getattr(res, f) for f in res.__dataclass_fields__}, **arrays,
                        "t": np.arange(N) * 1e-3, "z": np.zeros((N, 0)),
                        "reference": {k: np.resize(v, (N,) + v.shape[1:]) for k, v in res.reference.items()}})
    fig = tl.plot.tracking(long)
    line = fig.axes[0].get_lines()[1]
    assert len(line.get_xdata()) < 2 * MAX_DRAWN
    assert np.max(line.get_ydata()) == np.max(long.q[:, 0])
