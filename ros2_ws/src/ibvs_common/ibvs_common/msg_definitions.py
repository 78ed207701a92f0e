"""The ``ros2msg`` text of a message type with its dependencies, as MCAP and ``ros2 bag`` store it.

The format: the type's ``.msg`` file, then each nested type once, depth first, after a line of 80 ``=``
and ``MSG: pkg/Name``. The ``.msg`` files come from the installed ``share/<pkg>/msg/`` of a prefix in
``AMENT_PREFIX_PATH`` or of this Python environment (the ROS message wheels install them there); no
rosidl runtime is needed.
"""
from __future__ import annotations

import importlib
import os
import re
import sys
from functools import cache
from pathlib import Path

from ibvs_core.errors import IbvsInputError

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
              "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80


class MessageDefinitionError(IbvsInputError):
    """A message type's ``.msg`` file is not installed."""


def _split(type_name: str) -> tuple[str, str]:
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise MessageDefinitionError(f"not a message type name: {type_name!r}")


@cache
def msg_file_text(type_name: str) -> str:
    """The ``.msg`` text of ``pkg/msg/Name`` (or ``pkg/Name``)."""
    package, name = _split(type_name)
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    for prefix in prefixes:
        path = Path(prefix) / "share" / package / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    raise MessageDefinitionError(f"{package}/msg/{name}.msg not found under {prefixes}")


def nested_types(type_name: str) -> list[str]:
    """The non-primitive field types of a message, ``pkg/Name``, in order of appearance."""
    package, _ = _split(type_name)
    found = []
    for line in msg_file_text(type_name).splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        field_type = re.split(r"[\s\[<]", line, maxsplit=1)[0]
        if field_type in PRIMITIVES:
            continue
        full = field_type if "/" in field_type else f"{package}/{field_type}"
        full = "/".join(p for p in full.split("/") if p != "msg")
        if full not in found:
            found.append(full)
    return found


def full_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of ``type_name`` with every nested definition."""
    text = [msg_file_text(type_name).rstrip("\n")]
    seen: list[str] = []

    def visit(name: str) -> None:
        for nested in nested_types(name):
            if nested not in seen:
                seen.append(nested)
                text.append(f"{SEPARATOR}\nMSG: {nested}\n{msg_file_text(nested).rstrip(chr(10))}")
                visit(nested)

    visit(type_name)
    return "\n".join(text) + "\n"


def message_class(type_name: str):
    """``pkg/msg/Name`` -> the Python message class (ImportError/AttributeError when not installed)."""
    package, name = _split(type_name)
    return getattr(importlib.import_module(f"{package}.msg"), name)
