# Run by catkin only (catkin_python_setup); never call it directly.
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=['diffbot_base', 'diffbot_base.ros'], package_dir={'': 'src'}))
