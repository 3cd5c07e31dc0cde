"""Graph SLAM (slam_karto replacement) without ROS: config, correlative matcher, pose graph, mapper."""
from .config import KartoConfig  # noqa: F401
from .graph import PoseGraph  # noqa: F401
from .mapper import KartoSlam  # noqa: F401
from .matcher import CorrelativeMatcher, Match  # noqa: F401
