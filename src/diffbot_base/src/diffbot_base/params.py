"""Config dataclasses: ranges declared on the fields, and built from a ROS parameter dictionary
(no ROS import).

Declare a field's allowed values once, where its default is, and check them all in one place::

    @dataclass(frozen=True)
    class Config:
        rate: float = ranged(10.0, gt=0)              # [Hz]
        alpha: float = ranged(0.0, ge=0, le=1)
        model: str = ranged("diff", choices=MODELS)
        odom_frame: str = frame_field("odom")         # leading '/' stripped, must not be empty

        def __post_init__(self) -> None:
            check_ranges(self)                        # then any cross-field rule:
            if not self.b >= self.a:
                raise param_error("b", ">= 'a'", self.b)

Every rejected value reads the same: ``parameter 'rate' must be > 0, got 0.0`` (:func:`must_be`).

Nodes read their private namespace once (``rospy.get_param('~', {})``, see
``diffbot_base.ros.load_config``) and call :func:`config_from_params`. Defaults live only in the
dataclass; a wrong type is a ``ValueError`` naming the parameter; keys the dataclass does not
know are returned so the node can warn about them (this catches typos such as ``publish_rte``).
"""
from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Type, TypeVar

from .geometry import strip_frame

T = TypeVar("T")
_RULE = "diffbot_rule"      # the dataclass field metadata key of a field's rule


def must_be(name: str, what: str, value: Any, kind: str = "parameter") -> str:
    """The one wording of a rejected value: ``parameter 'rate' must be > 0, got 0.0``."""
    return f"{kind} '{name}' must be {what}, got {value!r}"


def param_error(name: str, what: str, value: Any) -> ValueError:
    """``ValueError(must_be(...))``: raise it for a rule a field declaration cannot say
    (a cross-field rule, a shape)."""
    return ValueError(must_be(name, what, value))


def _number(x: float) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


@dataclasses.dataclass(frozen=True)
class Range:
    """Allowed values of a number (bounds, optionally finite) or of a choice (``choices``)."""

    gt: Optional[float] = None
    ge: Optional[float] = None
    lt: Optional[float] = None
    le: Optional[float] = None
    finite: bool = False
    choices: Optional[Sequence[Any]] = None

    def allows(self, value: Any) -> bool:
        try:
            return ((self.choices is None or value in self.choices) and
                    (not self.finite or math.isfinite(value)) and
                    (self.gt is None or value > self.gt) and (self.ge is None or value >= self.ge) and
                    (self.lt is None or value < self.lt) and (self.le is None or value <= self.le))
        except TypeError:           # not a number
            return False

    def __str__(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(str(c) for c in self.choices)
        low = self.gt if self.gt is not None else self.ge
        high = self.lt if self.lt is not None else self.le
        if low is not None and high is not None:
            bounds = (f"in {'(' if self.gt is not None else '['}{_number(low)}, "
                      f"{_number(high)}{')' if self.lt is not None else ']'}")
        elif low is not None:
            bounds = f"{'>' if self.gt is not None else '>='} {_number(low)}"
        elif high is not None:
            bounds = f"{'<' if self.lt is not None else '<='} {_number(high)}"
        else:
            bounds = ""
        return " and ".join(part for part in ("finite" if self.finite else "", bounds) if part)

    def check(self, name: str, value: Any) -> Any:
        """``value`` if allowed (a list or tuple: every item), else a ``param_error``."""
        items = value if isinstance(value, (list, tuple)) and self.choices is None else (value,)
        if not all(self.allows(v) for v in items):
            raise param_error(name, str(self), value)
        return value


@dataclasses.dataclass(frozen=True)
class FrameId:
    """A tf frame id: the leading slash of old launch files and bags stripped; ``required``: not empty."""

    required: bool = True

    def check(self, name: str, value: Any) -> Any:
        if not isinstance(value, str):
            raise param_error(name, "a frame id", value)
        frame = strip_frame(value)
        if self.required and not frame:
            raise param_error(name, "a frame id", value)
        return frame


def ranged(default: Any = dataclasses.MISSING, *, gt: Optional[float] = None,
           ge: Optional[float] = None, lt: Optional[float] = None, le: Optional[float] = None,
           finite: bool = False, choices: Optional[Sequence[Any]] = None,
           default_factory: Any = dataclasses.MISSING) -> Any:
    """A dataclass field whose value (each item of a list value) :func:`check_ranges` checks:
    ``gt``/``ge``/``lt``/``le`` bounds, ``finite``, or membership of ``choices``."""
    return dataclasses.field(default=default, default_factory=default_factory,
                             metadata={_RULE: Range(gt, ge, lt, le, finite, choices)})


def frame_field(default: str, required: bool = True) -> Any:
    """A dataclass field holding a tf frame id (see :class:`FrameId`)."""
    return dataclasses.field(default=default, metadata={_RULE: FrameId(required)})


def check_ranges(config: Any) -> None:
    """Check every field declared with :func:`ranged` or :func:`frame_field` (call it from
    ``__post_init__``, before the cross-field rules); frame ids are stored stripped, also on a
    frozen dataclass."""
    for f in dataclasses.fields(config):
        rule = f.metadata.get(_RULE)
        if rule is not None:
            value = getattr(config, f.name)
            checked = rule.check(f.name, value)
            if checked is not value:
                object.__setattr__(config, f.name, checked)


def _coerce(name: str, value: Any, kind: Any) -> Any:
    if kind is bool:
        if isinstance(value, bool):
            return value
        raise param_error(name, "a bool (true/false)", value)
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise param_error(name, "a number", value)
        if not math.isfinite(value):
            raise param_error(name, "finite", value)
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise param_error(name, "an integer", value)
        return value
    if kind is str:
        if not isinstance(value, str):
            raise param_error(name, "a string", value)
        return value
    return value


def config_from_params(cls: Type[T], params: Mapping[str, Any] | None,
                       ignore: Tuple[str, ...] = ()) -> Tuple[T, List[str]]:
    """Return ``(cls(**known params), unknown keys)``.

    ``ignore`` lists keys that are valid in the namespace but not part of this config (for
    example sub-namespaces read by another object); they are neither used nor reported.
    Validation beyond types happens in ``cls.__post_init__`` (:func:`check_ranges`).
    """
    params = dict(params or {})
    hints = typing.get_type_hints(cls)
    kwargs: Dict[str, Any] = {}
    for field in dataclasses.fields(cls):
        if field.name in params:
            kwargs[field.name] = _coerce(field.name, params.pop(field.name), hints[field.name])
    unknown = sorted(k for k in params if k not in ignore)
    return cls(**kwargs), unknown
