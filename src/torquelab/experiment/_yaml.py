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

__all__ = ["load_yaml", "parse_value", "MAX_BYTES", "MAX_INT_DIGITS"]

MAX_BYTES = 1_000_000  # an experiment file is a few hundred bytes; more is a mistake
#: Digits of an integer in an experiment file: Python's own limit on converting text to int
#: (``sys.int_info.default_max_str_digits``), which would otherwise raise "Exceeds the limit (4300
#: digits)" naming no field; here the key and the line are named. Seeds and counts need < 40 digits.
MAX_INT_DIGITS = 4300

_INT_TAG = "tag:yaml.org,2002:int"


def _digits(node: yaml.Node) -> int:
    """Digits of an int scalar node (0 for any other node)."""
    if not isinstance(node, yaml.ScalarNode) or node.tag != _INT_TAG:
        return 0
    return sum(ch.isalnum() for ch in node.value)  # hex digits count too


def _too_long(where: str, node: yaml.Node) -> yaml.MarkedYAMLError:
    return yaml.MarkedYAMLError(None, None, f"{where}: expected an integer of at most MAX_INT_DIGITS = "
                                f"{MAX_INT_DIGITS} digits, got one of {_digits(node)}", node.start_mark)


class _Loader(yaml.SafeLoader):
    def construct_yaml_int(self, node):
        if _digits(node) > MAX_INT_DIGITS:  # a scalar not under a key (a --set value, a nested list)
            raise _too_long("a number", node)
        return super().construct_yaml_int(node)

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.MarkedYAMLError(None, None, "aliases (*name) are not allowed in experiment files",
                                       event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, value_node in node.value:
            if _digits(key_node) > MAX_INT_DIGITS:
                raise _too_long("a mapping key", key_node)
            key = self.construct_object(key_node, deep=True)
            if _digits(value_node) > MAX_INT_DIGITS:
                raise _too_long(str(key)[:40], value_node)
            if isinstance(value_node, yaml.SequenceNode):
                for i, item in enumerate(value_node.value):
                    if _digits(item) > MAX_INT_DIGITS:
                        raise _too_long(f"{str(key)[:40]}[{i}]", item)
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
_Loader.add_constructor(_INT_TAG, _Loader.construct_yaml_int)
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
