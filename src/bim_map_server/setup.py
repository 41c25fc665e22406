from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["bim_map_server", "bim_map_server.ifc2ogm"], package_dir={"": "src"}))
