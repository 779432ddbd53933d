"""Simulation of the closed loop: ``simulate(plant, controller, reference, ...) -> Result``.

``from_spec(result.spec)`` gives back the arguments of a run
(``simulate(**from_spec(spec))``), and ``Result.rerun()`` runs it again.
"""

from ._batch import BatchResult, batch_memory, simulate_batch
from ._fast import MAX_SUBSTEPS
from ._result import STATUS, Result
from ._simulate import simulate
from ._spec import from_spec
from ._watch import Watcher

__all__ = ["BatchResult", "MAX_SUBSTEPS", "Result", "STATUS", "batch_memory", "from_spec", "simulate", "simulate_batch", "Watcher"]
