"""Symbolic tools (SymPy): feedback linearization of nonlinear systems,
Euler-Lagrange equations from DH tables, and safe expression parsing.

Expressions read from files are parsed through a whitelist
(:func:`parse_expression`), never by ``eval``; the other entry points take
SymPy objects and numbers only and refuse strings. Every expression is
measured before SymPy expands it (``MAX_EXPRESSION_LENGTH``,
``MAX_EXPRESSION_NODES``, ``MAX_EXPRESSION_DEPTH``, ``MAX_DEGREE``,
``MAX_EXPANDED_TERMS``, ``MAX_CONSTANT_BITS``; intermediate results
``MAX_INTERMEDIATE_TERMS``) and the long steps carry a ``time_budget``
(default ``TIME_BUDGET`` seconds); see :mod:`torquelab.symbolic._limits`.
"""

from . import examples
from ._input_state import InputStateLinearizability, input_state_linearizability
from ._lagrange import LagrangeModel, lagrange
from ._lie import (
    RelativeDegree,
    SingularSet,
    ad,
    analyze_relative_degree,
    lie_bracket,
    lie_derivative,
    relative_degree,
    vector_relative_degree,
)
from ._limits import (
    MAX_CONSTANT_BITS,
    MAX_DEGREE,
    MAX_EXPANDED_TERMS,
    MAX_EXPRESSION_DEPTH,
    MAX_EXPRESSION_LENGTH,
    MAX_EXPRESSION_NODES,
    MAX_INTERMEDIATE_TERMS,
    TIME_BUDGET,
)
from ._linearize import MAX_GAIN, IOLinearization, NormalForm, default_gains, gains_from_poles, io_linearize
from ._parse import ALLOWED_FUNCTIONS, parse_expression
from ._plot import plot_internal_dynamics
from ._simulate import SimulationResult, simulate
from ._system import ControlAffineSystem
from ._zero_dynamics import Dynamics, Equilibrium

__all__ = [
    "ALLOWED_FUNCTIONS",
    "MAX_CONSTANT_BITS",
    "MAX_DEGREE",
    "MAX_EXPANDED_TERMS",
    "MAX_EXPRESSION_DEPTH",
    "MAX_EXPRESSION_LENGTH",
    "MAX_EXPRESSION_NODES",
    "MAX_GAIN",
    "MAX_INTERMEDIATE_TERMS",
    "TIME_BUDGET",
    "ControlAffineSystem",
    "Dynamics",
    "Equilibrium",
    "IOLinearization",
    "InputStateLinearizability",
    "LagrangeModel",
    "NormalForm",
    "RelativeDegree",
    "SimulationResult",
    "SingularSet",
    "ad",
    "analyze_relative_degree",
    "default_gains",
    "examples",
    "gains_from_poles",
    "input_state_linearizability",
    "io_linearize",
    "lagrange",
    "lie_bracket",
    "lie_derivative",
    "parse_expression",
    "plot_internal_dynamics",
    "relative_degree",
    "simulate",
    "vector_relative_degree",
]
