"""The parameter mechanism: ranges declared on dataclass fields, one check, one message format."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List

import pytest

from diffbot_base.params import (Range, check_ranges, config_from_params, frame_field, must_be,
                                 param_error, ranged)


@dataclass(frozen=True)
class Example:
    rate: float = ranged(10.0, gt=0)
    alpha: float = ranged(0.5, ge=0, le=1)
    ratio: float = ranged(0.4, gt=0, le=1)
    count: int = ranged(1, ge=1)
    size: float = ranged(1.0, gt=0, finite=True)
    model: str = ranged("diff", choices=("diff", "omni"))
    accel: List[float] = ranged(default_factory=lambda: [1.0, 3.0], gt=0)
    odom_frame: str = frame_field("odom")
    sensor_frame: str = frame_field("", required=False)
    low: float = 0.0
    high: float = 1.0

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.high > self.low:
            raise param_error("high", "> 'low'", self.high)


def test_defaults_pass_and_frames_are_stripped():
    assert Example() == Example(odom_frame="/odom")
    assert Example(sensor_frame="/laser").sensor_frame == "laser"
    assert Example(sensor_frame="").sensor_frame == ""


@pytest.mark.parametrize("kwargs, message", [
    ({"rate": 0.0}, "parameter 'rate' must be > 0, got 0.0"),
    ({"alpha": 1.5}, "parameter 'alpha' must be in [0, 1], got 1.5"),
    ({"ratio": 0.0}, "parameter 'ratio' must be in (0, 1], got 0.0"),
    ({"count": 0}, "parameter 'count' must be >= 1, got 0"),
    ({"size": math.inf}, "parameter 'size' must be finite and > 0, got inf"),
    ({"model": "tank"}, "parameter 'model' must be one of diff, omni, got 'tank'"),
    ({"accel": [1.0, -3.0]}, "parameter 'accel' must be > 0, got [1.0, -3.0]"),
    ({"odom_frame": "/"}, "parameter 'odom_frame' must be a frame id, got '/'"),
    ({"odom_frame": 3}, "parameter 'odom_frame' must be a frame id, got 3"),
    ({"high": -1.0}, "parameter 'high' must be > 'low', got -1.0"),
])
def test_one_message_format(kwargs, message):
    with pytest.raises(ValueError) as err:
        Example(**kwargs)
    assert str(err.value) == message


def test_nan_and_non_numbers_are_out_of_every_range():
    for value in (math.nan, "fast", None):
        with pytest.raises(ValueError, match="parameter 'rate' must be > 0"):
            Example(rate=value)


def test_range_wording():
    assert str(Range(gt=0)) == "> 0"
    assert str(Range(ge=0.5)) == ">= 0.5"
    assert str(Range(lt=0)) == "< 0"
    assert str(Range(le=0)) == "<= 0"
    assert str(Range(ge=0, lt=1)) == "in [0, 1)"
    assert str(Range(gt=0, lt=math.pi)) == "in (0, 3.14159)"
    assert str(Range(finite=True)) == "finite"
    assert Range(ge=0).allows(math.inf) and not Range(ge=0, finite=True).allows(math.inf)


def test_config_from_params_checks_types_then_ranges():
    cfg, unknown = config_from_params(Example, {"rate": 5, "odom_frame": "/o", "typo": 1})
    assert (cfg.rate, cfg.odom_frame, unknown) == (5.0, "o", ["typo"])
    with pytest.raises(ValueError, match="parameter 'rate' must be a number, got 'x'"):
        config_from_params(Example, {"rate": "x"})
    with pytest.raises(ValueError, match=r"parameter 'rate' must be > 0, got -1\.0"):
        config_from_params(Example, {"rate": -1})
    assert must_be("resolution", "> 0", 0, kind="field") == "field 'resolution' must be > 0, got 0"


def test_unchecked_fields_and_plain_dataclass_fields_are_left_alone():
    @dataclass
    class Plain:
        items: list = field(default_factory=list)
        rate: float = ranged(1.0, gt=0)

        def __post_init__(self) -> None:
            check_ranges(self)

    assert Plain().items == [] and Plain(rate=2.0).rate == 2.0
    with pytest.raises(ValueError, match="'rate'"):
        Plain(rate=0.0)
