"""Experiments: a file that describes a run, and what running it writes.

An experiment file (YAML) names a robot, the controller's own model of it, a
control law with its gains, a reference, how long and how to simulate, the
disturbances and the sensors. ``torquelab run FILE`` checks it against the
schema (:mod:`torquelab.experiment._schema`; every field and its unit are in
``docs/experiments.md``), runs it and writes an output folder: the resolved
experiment (every default written in), the Result, the time series
(``timeseries.parquet``; a CSV too for short runs), plots and ``report.html``.
``torquelab compare`` writes one such folder per law beside the comparison's
own resolved experiment (:mod:`torquelab.experiment._compare`).
"""

from ._build import Built, ExperimentError, apply_override, build, load, resolved, validate
from ._gains import default_gains
from ._schema import Experiment

__all__ = ["Built", "Experiment", "ExperimentError", "apply_override", "build", "default_gains", "load",
           "resolved", "validate"]
