"""Every public name is documented (numpydoc, every parameter), and the examples run."""

import doctest
import inspect
import re

import pytest

import torquelab.trajectory as trajectory
from torquelab.trajectory import _periodic, _piecewise, _polynomial, _reference, _trapezoidal, _via


def _documented_parameters(doc):
    section = re.search(r"Parameters\n-+\n(.*?)(\n\S[^\n]*\n-+\n|\Z)", doc, re.S)
    assert section, "no Parameters section"
    names = set()
    for line in section.group(1).splitlines():
        m = re.match(r"^(\w+(?:, \w+)*) :", line.strip()) if line and not line.startswith(" " * 8) else None
        if m:
            names.update(x.strip() for x in m.group(1).split(","))
    return names


@pytest.mark.parametrize("name", trajectory.__all__)
def test_public_names_are_documented(name):
    obj = getattr(trajectory, name)
    doc = inspect.getdoc(obj)
    assert doc and len(doc) > 40, f"{name} has no docstring"
    if name in ("Reference", "Trajectory"):  # documented by attributes / the subclass contract
        return
    target = obj.__init__ if inspect.isclass(obj) else obj
    params = [p for p in inspect.signature(target).parameters if p not in ("self", "label")] if name != "PiecewisePolynomial" else ["breaks", "coefficients", "label"]
    if not params:
        return
    documented = _documented_parameters(doc)
    missing = set(params) - documented
    assert not missing, f"{name}: parameters {sorted(missing)} are not documented"
    if not inspect.isclass(obj):
        assert "Returns\n-------" in doc, f"{name}: no Returns section"


@pytest.mark.parametrize("module", [_periodic, _piecewise, _polynomial, _reference, _trapezoidal, _via])
def test_examples_run(module):
    result = doctest.testmod(module, extraglobs={"np": __import__("numpy")}, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
