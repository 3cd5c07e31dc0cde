# Run by catkin only (catkin_python_setup); never call it directly.
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=['diffbot_nav_py', 'diffbot_nav_py.amcl', 'diffbot_nav_py.slam', 'diffbot_nav_py.slam.karto',
                                               'diffbot_nav_py.costmap', 'diffbot_nav_py.planning',
                                               'diffbot_nav_py.sim', 'diffbot_nav_py.safety', 'diffbot_nav_py.experiments',
                                               'diffbot_nav_py.ros'], package_dir={'': 'src'}))
