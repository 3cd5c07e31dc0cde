"""move_base's private namespace as config objects (no ROS import).

The node reads ``~`` once (``rospy.get_param('~', {})``) and hands the dictionary to
:func:`load_move_base`. Every config is built with :func:`diffbot_base.params.config_from_params`,
so the defaults live only on the dataclasses:

- ``~`` itself: :class:`.move_base.MoveBaseConfig` (sub-namespaces and ``recovery_behaviors`` are
  read below);
- ``~NavfnROS/`` (``~GlobalPlanner/`` with global_planner): :class:`.navfn.NavfnConfig`;
- ``~TrajectoryPlannerROS/`` (``~DWAPlannerROS/`` with dwa_local_planner):
  :class:`.trajectory_config.TrajectoryPlannerConfig`; ``controller_frequency`` (and ``dwa`` for
  DWAPlannerROS) default to move_base's, as upstream's planner reads them there too;
- ``~local_costmap/circumscribed_radius``: clearing_radius and aggressive_reset's distance
  (the costmaps' other keys are read by the costmaps, ``~global_costmap/`` and ``~local_costmap/``);
- ``~recovery_behaviors`` and each behaviour's ``~<name>/``: the recoveries (upstream's default
  list without it). RotateRecovery reads its limits in the local planner's namespace, as upstream.

A bad value raises ``ValueError`` naming the namespace; unknown keys and bad recovery lists are
returned as messages for the node to log (``move_base: `` in front).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Tuple, Type, TypeVar

from diffbot_base.params import config_from_params

from .move_base import CIRCUMSCRIBED_RADIUS, MoveBaseConfig
from .navfn import NavfnConfig
from .recovery import (CLEAR_TYPE, ROTATE_TYPE, ClearCostmapConfig, ClearCostmapRecovery, RotateConfig,
                       RotateRecovery)
from .trajectory_config import TrajectoryPlannerConfig

T = TypeVar("T")

GLOBAL_COSTMAP, LOCAL_COSTMAP = "global_costmap", "local_costmap"

# RotateRecovery's keys in the local planner's namespace: (name, upstream's deprecated name)
ROTATE_FROM_LOCAL_PLANNER = (("acc_lim_theta", "acc_lim_th"), ("max_vel_theta", "max_rotational_vel"),
                             ("min_in_place_vel_theta", "min_in_place_rotational_vel"),
                             ("yaw_goal_tolerance", None))
ROTATE_OWN = ("sim_granularity", "frequency")     # RotateRecovery's keys in its own namespace
AGGRESSIVE_RESET_FACTOR = 4.0                     # aggressive_reset keeps 4 circumscribed radii


@dataclass(frozen=True)
class LocalCostmapKeys:
    """The one key move_base itself reads in ``~local_costmap/`` (upstream's move_base.cpp)."""

    circumscribed_radius: float = CIRCUMSCRIBED_RADIUS   # m


@dataclass
class MoveBaseParams:
    """Everything move_base's namespace configures, ready to build the node's objects from."""

    move_base: MoveBaseConfig
    global_planner_ns: str                 # "NavfnROS" or "GlobalPlanner"
    navfn: NavfnConfig
    local_planner_ns: str                  # "TrajectoryPlannerROS" or "DWAPlannerROS"
    local_planner: TrajectoryPlannerConfig
    circumscribed_radius: float            # m, ~local_costmap/circumscribed_radius
    clearing_radius: float                 # m, clearing_radius, or the circumscribed radius if < 0
    recoveries: list = field(default_factory=list)
    # ("warn" | "error", text) in the order they arose, for the node to log
    messages: List[Tuple[str, str]] = field(default_factory=list)

    def warnings(self) -> List[str]:
        return [text for level, text in self.messages if level == "warn"]

    def errors(self) -> List[str]:
        return [text for level, text in self.messages if level == "error"]


def namespace(params: Mapping[str, Any], name: str) -> Dict[str, Any]:
    """The sub-namespace ``name`` (``a/b`` nests) of a parameter dictionary; {} where there is none."""
    ns: Any = params
    for part in name.strip("/").split("/"):
        ns = ns.get(part, {}) if isinstance(ns, Mapping) else {}
    return dict(ns) if isinstance(ns, Mapping) else {}


def load(cls: Type[T], params: Mapping[str, Any], ns: str, messages: List[Tuple[str, str]],
         ignore: Tuple[str, ...] = (), warn_unknown: bool = True) -> T:
    """``cls`` from the namespace ``ns``'s parameters; unknown keys become warnings."""
    try:
        config, unknown = config_from_params(cls, params, ignore)
    except (ValueError, TypeError) as err:
        raise ValueError(f"{ns}: {err}" if ns else str(err)) from err
    if warn_unknown:
        prefix = ns + "/" if ns else ""
        messages.extend(("warn", f"unknown parameter '~{prefix}{key}' ignored") for key in unknown)
    return config


def load_move_base(params: Mapping[str, Any]) -> MoveBaseParams:
    """move_base's configs and recoveries from its private namespace (``rospy.get_param('~')``)."""
    params = dict(params or {})
    messages: List[Tuple[str, str]] = []
    ignore = tuple(k for k, v in params.items() if isinstance(v, dict)) + ("recovery_behaviors",)
    config = load(MoveBaseConfig, params, "", messages, ignore)

    gp_ns = "GlobalPlanner" if config.base_global_planner.startswith("global_planner") else "NavfnROS"
    # the global planners' other upstream keys (global_planner has many) are accepted silently
    navfn = load(NavfnConfig, namespace(params, gp_ns), gp_ns, messages, warn_unknown=False)

    lp_ns = "DWAPlannerROS" if config.base_local_planner.startswith("dwa") else "TrajectoryPlannerROS"
    lp_params = namespace(params, lp_ns)
    lp_params.setdefault("controller_frequency", config.controller_frequency)
    if lp_ns == "DWAPlannerROS":
        lp_params.setdefault("dwa", True)
    local = load(TrajectoryPlannerConfig, lp_params, lp_ns, messages)
    if local.holonomic_robot:
        messages.append(("warn", f"{lp_ns}/holonomic_robot is true (the default): strafing samples are "
                                 "used; set it false for a differential drive"))

    circumscribed = load(LocalCostmapKeys, namespace(params, LOCAL_COSTMAP), LOCAL_COSTMAP, messages,
                         warn_unknown=False).circumscribed_radius
    clearing_radius = config.clearing_radius if config.clearing_radius >= 0 else circumscribed
    recoveries = load_recoveries(params, config, lp_params, circumscribed, messages)
    return MoveBaseParams(config, gp_ns, navfn, lp_ns, local, circumscribed, clearing_radius,
                          recoveries, messages)


def rotate_config(params: Mapping[str, Any], name: str, lp_params: Mapping[str, Any],
                  messages: List[Tuple[str, str]]) -> RotateConfig:
    """RotateRecovery ``name``: limits from the local planner's namespace, the rest from its own."""
    src: Dict[str, Any] = {}
    for key, deprecated in ROTATE_FROM_LOCAL_PLANNER:
        for k in (key, deprecated):
            if k is not None and k in lp_params:
                src[key] = lp_params[k]
                break
    own = namespace(params, name)
    src.update({k: v for k, v in own.items() if k in ROTATE_OWN})
    return load(RotateConfig, src, name, messages)


def clear_config(params: Mapping[str, Any], name: str, messages: List[Tuple[str, str]],
                 reset_distance=None) -> ClearCostmapConfig:
    """ClearCostmapRecovery ``name`` from its namespace (``reset_distance`` its default, if given)."""
    p = namespace(params, name)
    if reset_distance is not None:
        p.setdefault("reset_distance", reset_distance)
    if "layer_names" in p and not isinstance(p["layer_names"], (list, tuple)):
        p["layer_names"] = [p["layer_names"]]
    return load(ClearCostmapConfig, p, name, messages)


def load_recoveries(params: Mapping[str, Any], config: MoveBaseConfig, lp_params: Mapping[str, Any],
                    circumscribed: float, messages: List[Tuple[str, str]]) -> list:
    """``~recovery_behaviors`` (a list of {name, type}) as recovery objects; upstream's default list
    (conservative reset, rotate, aggressive reset, rotate) without it or when it is not usable."""
    spec = params.get("recovery_behaviors", None)
    out: list = []
    if spec is not None:
        if not isinstance(spec, list):
            messages.append(("error", "recovery_behaviors must be a list of {name, type}; using the default list"))
            spec = None
        else:
            for entry in spec:
                if not isinstance(entry, dict) or "name" not in entry or "type" not in entry:
                    messages.append(("error", "recovery_behaviors entry %r needs name and type; "
                                              "using the default list" % (entry,)))
                    out, spec = [], None
                    break
                kind = str(entry["type"]).replace("::", "/")
                if kind == CLEAR_TYPE:
                    out.append(ClearCostmapRecovery(entry["name"], clear_config(params, entry["name"], messages)))
                elif kind == ROTATE_TYPE:
                    out.append(RotateRecovery(entry["name"],
                                              rotate_config(params, entry["name"], lp_params, messages)))
                else:
                    messages.append(("error", "recovery behavior type %r is not available (%s, %s); "
                                              "using the default list" % (entry["type"], CLEAR_TYPE, ROTATE_TYPE)))
                    out, spec = [], None
                    break
    if spec is None:
        out = [ClearCostmapRecovery("conservative_reset", clear_config(params, "conservative_reset", messages,
                                                                       config.conservative_reset_dist))]
        rotate = RotateRecovery("rotate_recovery", rotate_config(params, "rotate_recovery", lp_params, messages))
        if config.clearing_rotation_allowed:
            out.append(rotate)
        out.append(ClearCostmapRecovery("aggressive_reset", clear_config(params, "aggressive_reset", messages,
                                                                         AGGRESSIVE_RESET_FACTOR * circumscribed)))
        if config.clearing_rotation_allowed:
            out.append(rotate)
    return out
