"""``torquelab linearize FILE``: feedback-linearize a system written in YAML.

The file (read with the experiment files' safe YAML loader; expressions parsed through a
whitelist, never evaluated)::

    name: nonworking_example
    states: [x1, x2]
    inputs: [u]
    f: ["x1*x2", "x2"]        # or F: [...] (general xdot = F(x, u), affine in u)
    g: ["0", "1"]             # one row per state
    h: ["x1"]
    params: {}                # name: value
    gains: [1, 1]             # optional: a_0 ... a_(r-1); or poles: [-1, -2]

Every problem with the file (missing, a folder, a pipe or device, larger than
1 MB, unreadable, not UTF-8, not YAML, a wrong field) is a ``ValueError``
naming the path and the field, which the command prints as one line (exit
status 2).

The whole analysis (the linearization, its report and the plot) runs under a
wall-clock budget, ``--time-budget`` (default :data:`TIME_BUDGET_S` = 60 s):
SymPy's simplifications have no bound of their own (``(x1 + x2 + 1)**40``
passes every size limit and still takes tens of seconds), so the command
stops with one line saying where it was when the budget is spent. The budget
interrupts a running step (``SIGALRM``, where the platform has it and the
command runs in the main thread); the library's between-step ``time_budget``
of :func:`torquelab.symbolic.io_linearize` is passed the same number.
"""

from __future__ import annotations

import math
import os
import signal
import threading
from contextlib import contextmanager
from pathlib import Path

HELP = "input-output linearize a nonlinear system from a YAML file and report its internal dynamics"

_KEYS = {"name", "states", "inputs", "f", "g", "F", "h", "params", "gains", "poles"}
_MAX_FILE_BYTES = 1_000_000  # a system file is a few hundred bytes; refuse before reading a huge one
#: Seconds the command may spend on the analysis, its report and the plot (``--time-budget``): the
#: lecture's systems take well under a second, a degree-40 polynomial system tens of seconds.
TIME_BUDGET_S = 60.0


def add_arguments(parser) -> None:
    parser.add_argument("file", help="YAML file describing the system (states, inputs, f, g or F, h, params)")
    parser.add_argument("--gains", type=float, nargs="+", help="outer-loop gains a_0 ... a_(r-1)")
    parser.add_argument("--plot", metavar="OUT.png", help="save a phase-plane plot of the internal dynamics")
    parser.add_argument("--time-budget", type=float, default=TIME_BUDGET_S, metavar="SECONDS",
                        help=f"give up after this many seconds of symbolic work (default {TIME_BUDGET_S:g})")


def _read_text(path: str | os.PathLike) -> str:
    from .._io import read_regular

    p = Path(path)
    try:
        if p.is_dir():
            raise ValueError(f"{path}: expected a YAML file, got a folder")
        return read_regular(p, _MAX_FILE_BYTES, "system file").decode("utf-8")
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: expected a UTF-8 text file (YAML), got undecodable bytes at position {exc.start}") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the file ({exc.strerror or exc})") from None


def _yaml_problem(exc) -> str:
    """One line from a PyYAML error: the problem and where it is."""
    problem = getattr(exc, "problem", None) or getattr(exc, "context", None) or type(exc).__name__
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return " ".join(f"{problem}{where}".split())


def load_system_file(path: str | os.PathLike):
    """Read a system YAML file: returns ``(system, options)`` with the outer-loop options.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    tuple of (ControlAffineSystem, dict)
        The system, and ``{"gains": ...}`` or ``{"poles": ...}`` when the file gives them.

    Raises
    ------
    ValueError
        Naming the path (and the field, for a wrong one), on any problem.
    """
    import yaml

    from ..symbolic import ControlAffineSystem

    from ..experiment._yaml import _Loader  # safe, no aliases or repeated keys, long integers named

    text = _read_text(path)
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({_yaml_problem(exc)})") from None
    except RecursionError:
        raise ValueError(f"{path}: not valid YAML (nested too deeply)") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping with keys states, inputs, f, g (or F), h; got {type(data).__name__}")
    unknown = sorted(map(str, set(data) - _KEYS))
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {unknown}; expected some of {sorted(_KEYS)}")
    for key in ("states", "inputs", "h"):
        if key not in data:
            raise ValueError(f"{path}: missing key {key!r}")
    name = data.get("name", Path(path).stem)
    if not isinstance(name, (str, int, float)) or isinstance(name, bool):
        raise ValueError(f"{path}: name: expected a text, got {type(name).__name__}")
    options = {k: data[k] for k in ("gains", "poles") if data.get(k) is not None}
    for key, value in options.items():
        if not isinstance(value, list):
            raise ValueError(f"{path}: {key}: expected a list of numbers, got {type(value).__name__}")
    params = data.get("params")
    try:
        system = ControlAffineSystem.from_strings(
            states=data["states"],
            inputs=data["inputs"],
            f=data.get("f"),
            g=data.get("g"),
            F=data.get("F"),
            h=data["h"],
            params={} if params is None else params,
            name=str(name),
        )
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    return system, options


def run(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from ..plot import save_figure
    from ..symbolic import io_linearize, plot_internal_dynamics

    budget = args.time_budget
    if not (math.isfinite(budget) and budget > 0):
        raise ValueError(f"--time-budget: expected a number of seconds > 0, got {budget}")
    system, options = load_system_file(args.file)
    if args.gains:
        options = {"gains": args.gains}
    stage = ["the linearization"]
    with _deadline(budget, args.file, stage):
        try:
            result = io_linearize(system, **options, time_budget=budget)
            stage[0] = "writing its report"
            text = result.text
        except ValueError as exc:
            if args.gains and "gains" in str(exc):
                raise ValueError(f"--gains: {exc}") from None
            raise ValueError(f"{args.file}: {exc}") from None
        except RecursionError:
            raise ValueError(f"{args.file}: the expressions are too deeply nested for the symbolic analysis") from None
        print(text)
        if args.plot:
            stage[0] = "the plot"
            fig = plot_internal_dynamics(result)
            try:
                save_figure(fig, args.plot)
            except OSError as exc:
                raise ValueError(f"--plot: cannot write {args.plot} ({exc.strerror or exc})") from None
            print(f"\nplot written to {args.plot}")
    return 0


class _OutOfTime(BaseException):  # not an Exception: no "except Exception" in SymPy may swallow it
    pass


@contextmanager
def _deadline(seconds: float, file: str, stage: list):
    """Interrupt the block after ``seconds`` (SIGALRM in the main thread; elsewhere only the library's checks)."""
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if not usable:
        yield
        return

    def expire(signum, frame):
        raise _OutOfTime

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    except _OutOfTime:
        raise ValueError(f"{file}: gave up after {seconds:g} s (--time-budget) during {stage[0]}; the expressions "
                         "are too large for a symbolic analysis (smaller degrees or fewer terms help), or pass a "
                         "larger --time-budget") from None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
