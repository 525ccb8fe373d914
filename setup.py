# The package's Python modules (python/kiwi_controller/), installed by catkin_python_setup().
# The python-can interface is registered as the entry point below; the devel space gets the
# same entry point from python/CMakeLists.txt (catkin does not run setup.py there).
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(
    packages=["kiwi_controller"],
    package_dir={"": "python"},
    entry_points={"can.interface": ["kiwi_udp = kiwi_controller.can_udp_bus:KiwiUdpBus"]},
))
