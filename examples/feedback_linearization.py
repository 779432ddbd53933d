"""Feedback linearization of the lecture's examples, derived and simulated.

Run: python examples/feedback_linearization.py [OUT_DIR]

For each example the law that makes y'' = v is derived symbolically, the
internal dynamics it leaves are analysed, and the closed loop is simulated.
Both lecture examples leave x2' = -x2^2 - x2 - 1 inside (x2 = y'/y, so the
output's own oscillation forces it): x2 escapes in finite time exactly when
y = x1 would cross zero. The lecture's own "working" law u = x1 - x1 x2 -
x2 - 1 is not the linearizing law (that is u = x1 - x2^2 - x2 - 1); it
happens to stabilize the system, which the last run shows.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from torquelab.symbolic import examples, io_linearize, plot_internal_dynamics, simulate  # noqa: E402


def main(out_dir: str | None = None) -> None:
    for build in (examples.working_example, examples.nonworking_example):
        system = build()
        lin = io_linearize(system)
        print(lin.text)
        run = simulate(system, lin, x0=[1.0, 0.5], t_final=10.0)
        print(f"-> simulated from x0 = (1, 0.5): success={run.success}: {run.message}\n")
        if out_dir:
            fig = plot_internal_dynamics(lin)
            fig.savefig(Path(out_dir) / f"{system.name}.png", dpi=100)
    lecture_law = "x1 - x1*x2 - x2 - 1"
    run = simulate(examples.working_example(), lecture_law, x0=[0.5, 0.5], t_final=20.0)
    print(f"lecture's law u = {lecture_law}: success={run.success}, x(t_final) = {run.x[-1].round(6).tolist()}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
