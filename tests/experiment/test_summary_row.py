"""The compare table's row (issue 19, item 7): the final error keeps its sign, a still joint settles at 0 s."""

import numpy as np

from torquelab.experiment._run import metrics_rows, summary_row
from torquelab.sim import Result


def run(e):
    t = np.linspace(0.0, 1.0, e.shape[0])
    zeros = np.zeros_like(e)
    return Result(t=t, q=e, qd=zeros, u=zeros, u_commanded=zeros, z=np.zeros((t.shape[0], 0)),
                  reference={"q": zeros, "qd": zeros, "qdd": zeros}, success=True, message="")


def test_final_error_keeps_the_sign_of_the_worst_joint():
    s = np.linspace(1.0, 0.0, 101)[:, None]
    row = summary_row("PD", run(np.hstack([0.1 + 0.4 * s, -0.3 + 0.2 * s])))  # ends at e = (0.1, -0.3)
    assert row["final e"] == -0.3  # the largest |e|, not |e|
    row = summary_row("PD", run(np.hstack([0.5 + 0.0 * s, -0.3 + 0.2 * s])))
    assert row["final e"] == 0.5


def test_a_still_joint_settles_at_zero():
    e = np.zeros((101, 2))
    e[:, 0] = np.exp(-np.linspace(0.0, 10.0, 101))
    rows = metrics_rows(run(e))
    assert rows[1][4] == 0.0 and rows[0][4] > 0.3  # settle [s] column
