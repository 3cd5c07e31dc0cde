"""The layered costmap (costmap_2d's LayeredCostmap + the parameter handling of Costmap2DROS).

No ROS. :func:`build_costmap` turns one costmap namespace of parameters (a dict, as
``rospy.get_param('~global_costmap')`` returns it) into a :class:`LayeredCostmap`. Both of
upstream's styles load:

* ``plugins: [{name: ..., type: costmap_2d::StaticLayer}, ...]`` with each layer's parameters in
  the sub-namespace ``<name>/`` (obstacle_range/raytrace_range also looked up in the costmap
  namespace, like upstream's searchParam);
* the pre-Hydro flat style of the thesis yaml (``static_map``, ``map_type``,
  ``observation_sources``, ``inflation_radius`` ... in the costmap namespace), which becomes
  ``static_layer`` (when ``static_map`` is true), ``obstacle_layer`` and ``inflation_layer``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from diffbot_base.params import check_ranges, config_from_params, frame_field, ranged

from ..grid import GridInfo
from .costmap2d import FREE_SPACE, NO_INFORMATION, Costmap2D
from .footprint import (footprint_from_radius, footprint_radii, pad_footprint, parse_footprint,
                        place)
from .layers import (InflationLayer, InflationLayerConfig, ObservationSourceConfig, ObstacleLayer,
                     ObstacleLayerConfig, StaticLayer, StaticLayerConfig)


@dataclass(frozen=True)
class CostmapConfig:
    """Costmap2DROS parameters (runtime defaults of costmap_2d)."""

    global_frame: str = frame_field("map", required=False)
    robot_base_frame: str = frame_field("base_link", required=False)
    update_frequency: float = ranged(5.0, ge=0)   # Hz, map update loop
    publish_frequency: float = ranged(0.0, ge=0)  # Hz, costmap topic (0: never)
    transform_tolerance: float = 0.3       # s, maximum age of the robot pose
    rolling_window: bool = False
    width: float = ranged(10.0, gt=0)      # m
    height: float = ranged(10.0, gt=0)     # m
    resolution: float = ranged(0.05, gt=0)  # m/cell
    origin_x: float = 0.0                  # m
    origin_y: float = 0.0                  # m
    track_unknown_space: bool = False
    robot_radius: float = ranged(0.46, gt=0)  # m, used without a footprint
    footprint_padding: float = 0.01        # m
    always_send_full_costmap: bool = False
    footprint_topic: str = "footprint"
    published_footprint_topic: str = "footprint"

    def __post_init__(self) -> None:
        check_ranges(self)


KNOWN_TYPES = {
    "costmap_2d::StaticLayer": "static", "costmap_2d::ObstacleLayer": "obstacle",
    "costmap_2d::VoxelLayer": "obstacle", "costmap_2d::InflationLayer": "inflation",
}
# keys of the flat style that belong to Costmap2DROS itself or are read by move_base / ignored
FLAT_KEYS = {"static_map", "map_type", "plugins", "footprint", "origin_z", "z_resolution",
             "z_voxels", "mark_threshold", "unknown_threshold", "publish_voxel_map"}


def _pick(cls, params: Dict[str, Any], **overrides) -> Any:
    names = {f.name for f in fields(cls)}
    chosen = {k: v for k, v in params.items() if k in names}
    chosen.update(overrides)
    config, _ = config_from_params(cls, chosen)
    return config


def _obstacle_config(layer_params: Dict[str, Any], parent: Dict[str, Any],
                     master_tracks_unknown: bool, flat: bool) -> Tuple[ObstacleLayerConfig, List[str]]:
    warnings = []
    p = dict(layer_params)
    for key, default in (("obstacle_range", 2.5), ("raytrace_range", 3.0)):
        if key not in p:
            p[key] = parent.get(key, default)
    if "track_unknown_space" not in p:
        p["track_unknown_space"] = master_tracks_unknown
    names = str(p.get("observation_sources", "") or "").split()
    sources = []
    for name in names:
        sp = p.get(name, {})
        if not isinstance(sp, dict):
            raise ValueError(f"observation source '{name}' has no parameter namespace (got {sp!r})")
        sp = dict(sp)
        sp.setdefault("obstacle_range", p["obstacle_range"])
        sp.setdefault("raytrace_range", p["raytrace_range"])
        known = {f.name for f in fields(ObservationSourceConfig)}
        for key in sorted(set(sp) - known):
            warnings.append(f"observation source '{name}': unknown parameter '{key}' ignored")
        try:
            sources.append(_pick(ObservationSourceConfig, sp, name=name))
        except ValueError as err:
            raise ValueError(f"observation source '{name}': {err}") from None
    cfg = _pick(ObstacleLayerConfig, {k: v for k, v in p.items() if k != "sources"},
                sources=tuple(sources))
    return cfg, warnings


def plugin_specs(params: Dict[str, Any]) -> List[Tuple[str, str, Dict[str, Any]]]:
    """(name, kind, layer params) of the layers a costmap namespace describes, in order."""
    plugins = params.get("plugins")
    specs = []
    if plugins is not None:
        if not isinstance(plugins, list):
            raise ValueError(f"plugins must be a list of {{name, type}}, got {plugins!r}")
        for entry in plugins:
            if not isinstance(entry, dict) or "name" not in entry or "type" not in entry:
                raise ValueError(f"plugins entry {entry!r} needs 'name' and 'type'")
            kind = KNOWN_TYPES.get(str(entry["type"]).replace("/", "::"))
            if kind is None:
                raise ValueError(f"plugin type {entry['type']!r} of layer '{entry['name']}' is not "
                                 f"supported (known: {', '.join(sorted(KNOWN_TYPES))})")
            sub = params.get(entry["name"], {})
            specs.append((str(entry["name"]), kind, dict(sub) if isinstance(sub, dict) else {}))
        return specs
    if params.get("static_map", False):
        p = {k: params[k] for k in ("map_topic", "unknown_cost_value", "lethal_cost_threshold",
                                    "track_unknown_space") if k in params}
        specs.append(("static_layer", "static", p))
    keys = ["max_obstacle_height", "raytrace_range", "obstacle_range", "track_unknown_space",
            "observation_sources", "out_of_view_decay_time", "shadow_depth"]
    p = {k: params[k] for k in keys if k in params}
    for source in str(params.get("observation_sources", "") or "").split():
        if source in params:
            p[source] = params[source]
    # the layer's own namespace (as upstream, whose flat style names the layer obstacle_layer and
    # reads <costmap>/obstacle_layer/..., e.g. footprint_clearing_enabled)
    own = params.get("obstacle_layer")
    if isinstance(own, dict):
        p.update(own)
    specs.append(("obstacle_layer", "obstacle", p))
    p = {k: params[k] for k in ("cost_scaling_factor", "inflation_radius") if k in params}
    specs.append(("inflation_layer", "inflation", p))
    return specs


class LayeredCostmap:
    """The master grid plus its layers, updated together."""

    def __init__(self, config: CostmapConfig, layers: List[Any], footprint: Optional[np.ndarray] = None) -> None:
        self.config = config
        self.layers = layers
        default = NO_INFORMATION if config.track_unknown_space else FREE_SPACE
        nx = max(1, int(round(config.width / config.resolution)))
        ny = max(1, int(round(config.height / config.resolution)))
        self.master = Costmap2D(GridInfo(config.resolution, nx, ny, config.origin_x, config.origin_y), default)
        self.set_footprint(footprint if footprint is not None else np.zeros((0, 2)))
        self.last_update: Optional[float] = None
        self.initialized = not any(isinstance(l, StaticLayer) for l in layers)

    # footprint ---------------------------------------------------------------------------------
    def set_footprint(self, footprint: np.ndarray) -> None:
        """Unpadded footprint (N, 2) [m]; empty -> the robot_radius 16-gon (not padded)."""
        fp = np.asarray(footprint, dtype=float).reshape(-1, 2)
        if len(fp) >= 3:
            self.unpadded_footprint = fp
            self.footprint = pad_footprint(fp, self.config.footprint_padding)
        else:
            self.unpadded_footprint = footprint_from_radius(self.config.robot_radius)
            self.footprint = self.unpadded_footprint
        self.inscribed_radius, self.circumscribed_radius = footprint_radii(self.footprint)
        if len(fp) < 3:
            self.inscribed_radius = self.circumscribed_radius = self.config.robot_radius

    def oriented_footprint(self, x: float, y: float, yaw: float) -> np.ndarray:
        return place(self.footprint, x, y, yaw)

    # layers ------------------------------------------------------------------------------------
    def layers_of(self, kind: str) -> List[Any]:
        return [l for l in self.layers if l.kind == kind]

    def set_static_map(self, data: np.ndarray, info: GridInfo) -> None:
        """A new map for the static layer(s); the master takes the map's geometry unless rolling."""
        for layer in self.layers_of("static"):
            layer.set_map(data, info)
        if not self.config.rolling_window and self.layers_of("static"):
            if self.master.info != info:
                self.master.resize(info)
        self.initialized = True

    def is_current(self, now: float) -> bool:
        return all(l.is_current(now) for l in self.layers_of("obstacle"))

    def seen(self) -> Optional[np.ndarray]:
        """Bool grid (master geometry) of the cells an obstacle layer has observed (the seen
        floor; beyond upstream), None before the first update or without an obstacle layer."""
        grids = [l.seen for l in self.layers_of("obstacle")
                 if l.seen is not None and l.info == self.master.info]
        if not grids:
            return None
        return np.logical_or.reduce(grids) if len(grids) > 1 else grids[0]

    def reset(self) -> None:
        """clear_costmaps: every layer back to its initial state, the master re-made."""
        for layer in self.layers:
            layer.reset()
        self.master.reset()

    def update_map(self, robot_x: float, robot_y: float, robot_yaw: float, now: float) -> None:
        """One update cycle: move the rolling window, rebuild the master from the layers."""
        if self.config.rolling_window:
            info = self.master.info
            self.master.update_origin(robot_x - 0.5 * info.size_x, robot_y - 0.5 * info.size_y)
        self.master.reset()
        fp = self.oriented_footprint(robot_x, robot_y, robot_yaw)
        for layer in self.layers:
            layer.update_costs(self.master, now=now, footprint_world=fp,
                               inscribed_radius=self.inscribed_radius)
        self.last_update = now

    def clear_around(self, robot_x: float, robot_y: float, reset_distance: float,
                     layer_names: List[str], invert: bool = False) -> int:
        """clear_costmap_recovery: layers named in ``layer_names`` lose what lies outside
        (inside if ``invert``) the square of side reset_distance centred on the robot.

        A layer is clearable when its name contains one of ``layer_names``, or - so that the
        default ["obstacles"] works with the flat-style ``obstacle_layer`` - when ``layer_names``
        contains "obstacles" and the layer is an obstacle layer. Returns the number of layers cleared.
        """
        keep = self.master.window_mask(robot_x, robot_y, reset_distance, reset_distance)
        if invert:
            keep = ~keep
        count = 0
        for layer in self.layers_of("obstacle"):
            if any(n in layer.name for n in layer_names) or "obstacles" in layer_names:
                layer.clear_outside(keep)
                count += 1
        return count

    def drain_warnings(self) -> List[str]:
        out = []
        for layer in self.layers_of("obstacle"):
            out.extend(layer.warnings)
            layer.warnings.clear()
        return out


def build_costmap(params: Optional[Dict[str, Any]]) -> Tuple[LayeredCostmap, List[str]]:
    """A LayeredCostmap from one costmap namespace of parameters; (costmap, warnings).

    Raises ``ValueError`` naming the parameter for invalid values (wrong type, bad footprint,
    unknown plugin type).
    """
    params = dict(params or {})
    warnings: List[str] = []
    config = _pick(CostmapConfig, params)
    try:
        footprint = parse_footprint(params.get("footprint", []))
    except ValueError as err:
        raise ValueError(f"footprint: {err}")
    layers: List[Any] = []
    for name, kind, lp in plugin_specs(params):
        if kind == "static":
            layers.append(StaticLayer(name, _pick(StaticLayerConfig, lp)))
        elif kind == "obstacle":
            cfg, w = _obstacle_config(lp, params, config.track_unknown_space,
                                      params.get("plugins") is None)
            warnings.extend(w)
            layers.append(ObstacleLayer(name, cfg))
        else:
            layers.append(InflationLayer(name, _pick(InflationLayerConfig, lp)))
    if params.get("plugins") is None and params.get("map_type", "costmap") == "voxel":
        warnings.append("map_type voxel: using a 2-D obstacle layer (no voxel grid)")
    if params.get("origin_x") is not None and config.rolling_window:
        warnings.append("origin_x/origin_y are ignored with rolling_window (the window follows the robot)")
    known = ({f.name for f in fields(CostmapConfig)} | FLAT_KEYS
             | {"observation_sources", "obstacle_range", "raytrace_range", "max_obstacle_height",
                "cost_scaling_factor", "inflation_radius", "map_topic", "unknown_cost_value",
                "lethal_cost_threshold", "out_of_view_decay_time", "shadow_depth"}
             | {n for n, _, _ in plugin_specs(params)}
             | set(str(params.get("observation_sources", "") or "").split()))
    for key in sorted(set(params) - known):
        warnings.append(f"unknown parameter '{key}' ignored")
    return LayeredCostmap(config, layers, footprint), warnings
