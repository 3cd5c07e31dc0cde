"""RBPF SLAM (gmapping replacement) without ROS: config, motion model, scan matcher, filter."""
from .config import GmappingConfig  # noqa: F401
from .rbpf import GridSlam  # noqa: F401
from .scan import LaserGeometry, Scan, laser_geometry  # noqa: F401
