"""The ROS side of diffbot_base (with conversions.py, the only diffbot_base code that imports rospy
or messages): the node adapters ``*_node.py``, the tf helpers (:mod:`.tf`) and :func:`load_config`,
the one way every diffbot node reads its parameters. diffbot_nav_py keeps its adapters the same way,
in ``diffbot_nav_py/ros/``."""
from __future__ import annotations

from typing import Any, Mapping, Optional, Tuple, Type, TypeVar

import rospy

from ..params import config_from_params

T = TypeVar("T")


def load_config(cls: Type[T], node: str, ignore: Tuple[str, ...] = (),
                params: Optional[Mapping[str, Any]] = None) -> T:
    """Read the node's private parameters once into ``cls`` (a config dataclass); ``params``
    replaces them when the node has already read (and filtered) them itself.

    Unknown keys get a warning each (typos), the effective config is logged at start-up, and a
    bad value is fatal with a message naming the parameter — the one thing a node may die of.
    """
    try:
        config, unknown = config_from_params(
            cls, rospy.get_param("~", {}) if params is None else params, ignore)
    except ValueError as err:
        rospy.logfatal("%s: %s", node, err)
        raise SystemExit(2)
    for key in unknown:
        rospy.logwarn("%s: unknown parameter '~%s' ignored", node, key)
    rospy.loginfo("%s: %s", node, config)
    return config
