"""``torquelab linearize FILE``: feedback-linearize a system written in YAML.

The file (read with ``yaml.safe_load``; expressions parsed through a
whitelist, never evaluated)::

    name: nonworking_example
    states: [x1, x2]
    inputs: [u]
    f: ["x1*x2", "x2"]        # or F: [...] (general xdot = F(x, u), affine in u)
    g: ["0", "1"]             # one row per state
    h: ["x1"]
    params: {}                # name: value
    gains: [1, 1]             # optional: a_0 ... a_(r-1); or poles: [-1, -2]
"""

from __future__ import annotations

import os
from pathlib import Path

HELP = "input-output linearize a nonlinear system from a YAML file and report its internal dynamics"

_KEYS = {"name", "states", "inputs", "f", "g", "F", "h", "params", "gains", "poles"}


def add_arguments(parser) -> None:
    parser.add_argument("file", help="YAML file describing the system (states, inputs, f, g or F, h, params)")
    parser.add_argument("--gains", type=float, nargs="+", help="outer-loop gains a_0 ... a_(r-1)")
    parser.add_argument("--plot", metavar="OUT.png", help="save a phase-plane plot of the internal dynamics")


def load_system_file(path: str | os.PathLike):
    """Read a system YAML file: returns ``(system, options)`` with the outer-loop options."""
    import yaml

    from ..symbolic import ControlAffineSystem

    text = Path(path).read_text(encoding="utf-8")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping with keys states, inputs, f, g (or F), h; got {type(data).__name__}")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {unknown}; expected some of {sorted(_KEYS)}")
    for key in ("states", "inputs", "h"):
        if key not in data:
            raise ValueError(f"{path}: missing key {key!r}")
    system = ControlAffineSystem.from_strings(
        states=data["states"],
        inputs=data["inputs"],
        f=data.get("f"),
        g=data.get("g"),
        F=data.get("F"),
        h=data["h"],
        params=data.get("params") or {},
        name=str(data.get("name", Path(path).stem)),
    )
    options = {k: data[k] for k in ("gains", "poles") if data.get(k) is not None}
    return system, options


def run(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from ..plot import save_figure
    from ..symbolic import io_linearize, plot_internal_dynamics

    system, options = load_system_file(args.file)
    if args.gains:
        options = {"gains": args.gains}
    result = io_linearize(system, **options)
    print(result.report())
    if args.plot:
        fig = plot_internal_dynamics(result)
        save_figure(fig, args.plot)
        print(f"\nplot written to {args.plot}")
    return 0
