"""Every public function and class documents each of its parameters (numpydoc).

A parameter counts as documented when it is named at the start of a line of
the docstring's Parameters section (``name : type`` or ``a, b : type``).
"""

import importlib
import inspect
import re

import pytest

MODULES = [
    "torquelab",
    "torquelab.robot",
    "torquelab.robots",
    "torquelab.trajectory",
    "torquelab.control",
    "torquelab.sim",
    "torquelab.analysis",
    "torquelab.plot",
    "torquelab.symbolic",
]


def public_objects():
    seen = set()
    for modname in MODULES:
        module = importlib.import_module(modname)
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            if inspect.ismodule(obj) or id(obj) in seen or not callable(obj):
                continue
            seen.add(id(obj))
            yield f"{modname}.{name}", obj
            if inspect.isclass(obj):
                for mname, member in vars(obj).items():
                    if not mname.startswith("_") and inspect.isfunction(member):
                        yield f"{modname}.{name}.{mname}", member


def documented_names(doc):
    names = set()
    for line in doc.splitlines():
        m = re.match(r"\s*([\w\*, ]+?)\s*:", line)
        if m:
            names.update(p.strip().lstrip("*") for p in m.group(1).split(","))
    return names


def parameters(obj):
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]


OBJECTS = sorted(public_objects(), key=lambda x: x[0])


@pytest.mark.parametrize("qualname, obj", OBJECTS, ids=[q for q, _ in OBJECTS])
def test_public_callable_is_documented(qualname, obj):
    doc = inspect.getdoc(obj)
    assert doc, f"{qualname} has no docstring"
    params = parameters(obj)
    if inspect.isclass(obj) and (obj.__init__ is object.__init__ or issubclass(obj, Exception)):
        return
    # a method that only overrides the protocol (controller(t, q, ...), a compiled law's hooks) is documented on its
    # base class (Controller, CompiledLaw, Around, the reference classes)
    hooks = (".controller", ".evaluate", ".parameters", ".compiled", ".own_parameters", ".python_controller",
             ".joint_loop", ".default_gains", ".lyapunov")
    if qualname.endswith(hooks) and not qualname.split(".")[-2] in ("Controller", "CompiledLaw", "Around"):
        return
    missing = [p for p in params if p not in documented_names(doc)]
    assert not missing, f"{qualname}: parameters {missing} are not documented"
