"""Build a frozen config dataclass from a ROS parameter dictionary (no ROS import).

Nodes read their private namespace once (``rospy.get_param('~', {})``) and call
:func:`config_from_params`. Defaults live only in the dataclass; a wrong type is a
``ValueError`` naming the parameter; keys the dataclass does not know are returned so the
node can warn about them (this catches typos such as ``publish_rte``).
"""
from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any, Dict, List, Mapping, Tuple, Type, TypeVar

T = TypeVar("T")


def _coerce(name: str, value: Any, kind: Any) -> Any:
    if kind is bool:
        if isinstance(value, bool):
            return value
        raise ValueError(f"parameter '{name}' must be a bool (true/false), got {value!r}")
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"parameter '{name}' must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"parameter '{name}' must be finite, got {value!r}")
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ValueError(f"parameter '{name}' must be an integer, got {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ValueError(f"parameter '{name}' must be a string, got {value!r}")
        return value
    return value


def config_from_params(cls: Type[T], params: Mapping[str, Any] | None,
                       ignore: Tuple[str, ...] = ()) -> Tuple[T, List[str]]:
    """Return ``(cls(**known params), unknown keys)``.

    ``ignore`` lists keys that are valid in the namespace but not part of this config (for
    example sub-namespaces read by another object); they are neither used nor reported.
    Validation beyond types happens in ``cls.__post_init__``.
    """
    params = dict(params or {})
    hints = typing.get_type_hints(cls)
    kwargs: Dict[str, Any] = {}
    for field in dataclasses.fields(cls):
        if field.name in params:
            kwargs[field.name] = _coerce(field.name, params.pop(field.name), hints[field.name])
    unknown = sorted(k for k in params if k not in ignore)
    return cls(**kwargs), unknown
