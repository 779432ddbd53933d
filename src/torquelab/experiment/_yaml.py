"""Reading experiment files: safe YAML, nothing executed.

PyYAML's ``SafeLoader`` builds only plain data (no tags that make objects).
On top of it this loader refuses aliases (a few lines of ``&a``/``*a`` can
expand into an exponentially large document), refuses a key given twice in a
mapping (YAML would silently keep the last), reads ``1e-3`` as a number (YAML
1.1 wants ``1.0e-3``; everyone writes the former), and refuses files over
:data:`MAX_BYTES`.
"""

from __future__ import annotations

import os
import re
from typing import Any

import yaml

__all__ = ["load_yaml", "parse_value", "MAX_BYTES"]

MAX_BYTES = 1_000_000  # an experiment file is a few hundred bytes; more is a mistake

class _Loader(yaml.SafeLoader):
    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.MarkedYAMLError(None, None, "aliases (*name) are not allowed in experiment files",
                                       event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
            except TypeError:
                raise yaml.MarkedYAMLError(None, None, f"a mapping key must be plain text, got {key!r:.40}",
                                           key_node.start_mark) from None
            if duplicate:
                raise yaml.MarkedYAMLError(None, None, f"the key {key!r} is given twice", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


# numbers like 1e-3 and 2E5 (no dot) are floats, as in YAML 1.2
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _message(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    if mark is not None:
        return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    return " ".join(problem.split())


def parse_value(text: str, where: str) -> Any:
    """A YAML scalar or flow value (``--set`` values): ``200``, ``[1, 2]``, ``null``, ``PD``.

    Parameters
    ----------
    text : str
        The value as written.
    where : str
        Its name in messages.

    Returns
    -------
    object
        Plain data.
    """
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader
    except yaml.YAMLError as exc:
        raise ValueError(f"{where}: not a YAML value ({_message(exc)})") from None
    except RecursionError:
        raise ValueError(f"{where}: nested too deeply") from None


def load_yaml(path: str | os.PathLike) -> dict[str, Any]:
    """The mapping in an experiment file.

    Parameters
    ----------
    path : str or path-like
        A YAML file of at most ``MAX_BYTES`` bytes.

    Returns
    -------
    dict
        Plain data (dicts, lists, str, int, float, bool, None).

    Raises
    ------
    ValueError
        Naming the file and the line for bad YAML, or a file over ``MAX_BYTES``;
        an integer of more digits than Python converts (``MAX_INT_DIGITS``) or
        a mapping key that is not text, naming the key and the line.
    OSError
        When it cannot be read, or is not a regular file (a FIFO with no
        writer would block the read forever; a device never ends).
    """
    from .._io import read_regular

    path = os.fspath(path)
    data = read_regular(path, MAX_BYTES, "experiment file (a few hundred bytes)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    try:
        value = yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {_message(exc)}") from None
    except RecursionError:
        raise ValueError(f"{path}: not an experiment: nested too deeply") from None
    if not isinstance(value, dict):
        raise ValueError(f"{path}: expected a mapping of fields (name: value), got {type(value).__name__}")
    return value
