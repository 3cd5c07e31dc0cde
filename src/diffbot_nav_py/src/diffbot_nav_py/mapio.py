"""Map files as map_server reads and map_saver writes them (yaml + image), no ROS.

Semantics follow map_server (wiki.ros.org/map_server): ``image`` relative to the yaml's
directory unless absolute; required ``resolution``, ``origin`` [x, y, yaw], ``negate``,
``occupied_thresh``, ``free_thresh``; optional ``mode`` trinary (default) | scale | raw. Pixels:
the channels are averaged (alpha included in trinary mode or when the image has no alpha
channel); ``negate`` inverts; raw keeps the byte; otherwise p = (255 - avg) / 255 and
p > occupied_thresh → 100, p < free_thresh → 0, else -1 (trinary, or a transparent pixel) or
1 + 98·(p − free)/(occ − free) (scale). The image's top row becomes the grid's last row.

Saving follows map_saver: a binary P5 pgm (free 254, occupied 0, unknown 205) with the
``# CREATOR`` comment, and a yaml naming the image; unlike upstream (issue #825) the yaml holds
the thresholds actually used (see save_map), and load → save → load is the identity on trinary maps.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, Dict, Tuple

import numpy as np
import yaml
from PIL import Image

from diffbot_base.params import must_be, param_error

from .grid import GridInfo

MODES = ("trinary", "scale", "raw")
REQUIRED_FIELDS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


class MapLoadError(ValueError):
    """A map yaml or image that cannot be loaded; the message names the field or the file."""


@dataclass
class OccupancyMap:
    """An occupancy grid: ``data`` int8 (height, width), -1 unknown, 0 free, 100 occupied, 1..99 in between."""

    data: np.ndarray
    info: GridInfo
    metadata: Dict[str, Any] = field(default_factory=dict)  # the yaml fields it was loaded with

    def __post_init__(self) -> None:
        if self.data.shape != self.info.shape:
            raise ValueError(f"map data shape {self.data.shape} does not match its info {self.info.shape}")

    @property
    def occupied(self) -> np.ndarray:
        """Bool grid of lethal cells (100)."""
        return self.data == 100

    @property
    def free(self) -> np.ndarray:
        """Bool grid of free cells (0)."""
        return self.data == 0

    @property
    def unknown(self) -> np.ndarray:
        """Bool grid of unknown cells (-1)."""
        return self.data < 0


def _bad_field(path: str, key: str, what: str, value: Any) -> MapLoadError:
    return MapLoadError(f"{path}: {must_be(key, what, value, kind='field')}")


def _number(doc: Dict[str, Any], key: str, path: str) -> float:
    value = doc[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _bad_field(path, key, "a finite number", value)
    return float(value)


def read_map_yaml(yaml_path: str) -> Dict[str, Any]:
    """Parse and validate a map yaml; returns its fields with ``image`` made absolute."""
    try:
        with open(yaml_path, "r") as stream:
            doc = yaml.safe_load(stream)
    except OSError as err:
        raise MapLoadError(f"cannot read map yaml '{yaml_path}': {err.strerror}") from err
    except yaml.YAMLError as err:
        raise MapLoadError(f"map yaml '{yaml_path}' does not parse: {err}") from err
    if not isinstance(doc, dict):
        raise MapLoadError(f"map yaml '{yaml_path}' is not a mapping of fields")
    for key in REQUIRED_FIELDS:
        if key not in doc:
            raise MapLoadError(f"{yaml_path}: the map yaml has no '{key}' field")
    image = doc["image"]
    if not isinstance(image, str) or not image:
        raise _bad_field(yaml_path, "image", "a non-empty file name", image)
    origin = doc["origin"]
    if not (isinstance(origin, (list, tuple)) and len(origin) == 3 and
            all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin)):
        raise _bad_field(yaml_path, "origin", "[x, y, yaw]", origin)
    resolution = _number(doc, "resolution", yaml_path)
    if not resolution > 0:
        raise _bad_field(yaml_path, "resolution", "> 0", resolution)
    negate = doc["negate"]
    if negate not in (0, 1, True, False):
        raise _bad_field(yaml_path, "negate", "0 or 1", negate)
    occ = _number(doc, "occupied_thresh", yaml_path)
    free = _number(doc, "free_thresh", yaml_path)
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise _bad_field(yaml_path, "mode", "one of " + ", ".join(MODES), mode)
    if not os.path.isabs(image):
        image = os.path.join(os.path.dirname(os.path.abspath(yaml_path)), image)
    return {"image": image, "resolution": resolution, "origin": [float(v) for v in origin],
            "negate": int(bool(negate)), "occupied_thresh": occ, "free_thresh": free, "mode": mode}


def image_to_grid(pixels: np.ndarray, has_alpha: bool, negate: bool, occupied_thresh: float,
                  free_thresh: float, mode: str = "trinary") -> np.ndarray:
    """Convert image pixels (rows top-down, (H, W) or (H, W, C) uint8) to grid values int8 (rows bottom-up)."""
    pixels = np.asarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    channels = pixels.shape[2]
    use_alpha_in_avg = mode == "trinary" or not has_alpha
    colour = pixels if use_alpha_in_avg else pixels[:, :, :channels - 1]
    avg = colour.astype(np.float64).sum(axis=2) / colour.shape[2]
    if mode != "raw":
        # upstream averages into an integer (the sum divided by the channel count, truncated)
        avg = np.floor(avg)
    if negate:
        avg = 255.0 - avg
    if mode == "raw":
        grid = avg.astype(np.int64).astype(np.uint8).view(np.int8)
        return np.ascontiguousarray(grid[::-1])
    p = (255.0 - avg) / 255.0
    grid = np.full(avg.shape, -1, dtype=np.int8)
    if mode == "scale":
        mid = 1.0 + 98.0 * (p - free_thresh) / (occupied_thresh - free_thresh)
        grid[:] = np.clip(mid, 1, 99).astype(np.int8)
        if has_alpha:
            alpha = pixels[:, :, channels - 1]
            grid[alpha < 255] = -1
    grid[p > occupied_thresh] = 100
    grid[p < free_thresh] = 0
    return np.ascontiguousarray(grid[::-1])


def load_image_map(image_path: str, resolution: float, origin=(0.0, 0.0, 0.0), negate: bool = False,
                   occupied_thresh: float = 0.65, free_thresh: float = 0.196,
                   mode: str = "trinary") -> OccupancyMap:
    """Load an image (pgm, png, bmp, ...) as an occupancy map with the given placement and thresholds."""
    try:
        with Image.open(image_path) as img:
            img.load()
            bands = img.getbands()
            if img.mode in ("I;16", "I;16B", "I", "F"):
                img = img.convert("L")
                bands = ("L",)
            elif img.mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
                bands = img.getbands()
            elif img.mode not in ("L", "LA", "RGB", "RGBA", "1"):
                img = img.convert("RGB")
                bands = img.getbands()
            pixels = np.asarray(img.convert("L") if img.mode == "1" else img, dtype=np.uint8)
    except FileNotFoundError as err:
        raise MapLoadError(f"map image '{image_path}' does not exist") from err
    except OSError as err:
        raise MapLoadError(f"map image '{image_path}' cannot be read: {err}") from err
    has_alpha = "A" in bands
    data = image_to_grid(pixels, has_alpha, negate, occupied_thresh, free_thresh, mode)
    info = GridInfo(resolution, data.shape[1], data.shape[0], float(origin[0]), float(origin[1]), float(origin[2]))
    meta = {"image": image_path, "resolution": resolution, "origin": list(origin), "negate": int(bool(negate)),
            "occupied_thresh": occupied_thresh, "free_thresh": free_thresh, "mode": mode}
    return OccupancyMap(data, info, meta)


def load_map(yaml_path: str) -> OccupancyMap:
    """Load a map_server yaml and its image. Raises MapLoadError naming the bad field or file."""
    doc = read_map_yaml(yaml_path)
    return load_image_map(doc["image"], doc["resolution"], doc["origin"], bool(doc["negate"]),
                          doc["occupied_thresh"], doc["free_thresh"], doc["mode"])


def grid_to_pgm_pixels(data: np.ndarray, occupied_thresh: float = 0.65, free_thresh: float = 0.25) -> np.ndarray:
    """map_saver's pixel values (rows top-down): cell 0..free → 254, ≥ occ → 0, anything else → 205.

    The thresholds are fractions of the cell value 100 (map_saver's ``--free 25`` is 0.25).
    """
    data = np.asarray(data).astype(np.int16)
    pixels = np.full(data.shape, 205, dtype=np.uint8)
    pixels[(data >= 0) & (data <= round(free_thresh * 100))] = 254
    pixels[data >= round(occupied_thresh * 100)] = 0
    return np.ascontiguousarray(pixels[::-1])


def save_map(occupancy_map: OccupancyMap, basename: str, occupied_thresh: float = 0.65,
             free_thresh: float = 0.25) -> Tuple[str, str]:
    """Write ``basename``.pgm (P5) and ``basename``.yaml as map_saver does; returns both paths.

    Cells with value ≤ free_thresh·100 are free (254), ≥ occupied_thresh·100 occupied (0), the
    rest unknown (205); map_saver's defaults are --occ 65 --free 25. The yaml's ``image`` is the
    pgm's file name (relative to the yaml, so the pair can be moved together) and it records the
    thresholds used — clamped (free < 0.196, occupied < 1) so that 254/205/0 read back as
    free/unknown/occupied and load → save → load is the identity on trinary maps.
    """
    if not 0.0 <= free_thresh < occupied_thresh:
        raise param_error("free_thresh", "in [0, 'occupied_thresh')", free_thresh)
    if not occupied_thresh <= 1.0:
        raise param_error("occupied_thresh", "<= 1", occupied_thresh)
    info = occupancy_map.info
    pixels = grid_to_pgm_pixels(occupancy_map.data, occupied_thresh, free_thresh)
    pgm_path, yaml_path = basename + ".pgm", basename + ".yaml"
    os.makedirs(os.path.dirname(os.path.abspath(pgm_path)), exist_ok=True)
    header = (f"P5\n# CREATOR: map_saver.cpp {info.resolution:.3f} m/pix\n"
              f"{info.width} {info.height}\n255\n").encode("ascii")
    with open(pgm_path, "wb") as out:
        out.write(header)
        out.write(pixels.tobytes())
    # 205 (unknown) reads back as p = 50/255 = 0.19608: a free threshold at or above it would turn
    # unknown into free, and an occupied threshold of 1 would never mark 0 (p = 1) occupied
    yaml_occ = min(float(occupied_thresh), 0.99)
    yaml_free = min(float(free_thresh), 0.196)
    with open(yaml_path, "w") as out:
        out.write(f"image: {os.path.basename(pgm_path)}\n")
        out.write(f"resolution: {float(info.resolution)!r}\n")
        out.write(f"origin: [{float(info.origin_x)!r}, {float(info.origin_y)!r}, {float(info.origin_yaw)!r}]\n")
        out.write(f"negate: 0\noccupied_thresh: {yaml_occ!r}\nfree_thresh: {yaml_free!r}\n")
    return pgm_path, yaml_path
