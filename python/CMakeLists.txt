# The python-can interface `kiwi_udp` (kiwi_controller/can_udp_bus.py) is found by python-can
# through the entry point group `can.interface` (importlib.metadata). In the install space
# setuptools writes it from setup.py; catkin never runs setup.py for the devel space, so the
# same entry point (read from setup.py: one source) goes into an egg-info beside the devel
# space's Python modules.
file(STRINGS ${PROJECT_SOURCE_DIR}/setup.py _kiwi_py_entry REGEX "\"kiwi_udp = [A-Za-z_.]+:[A-Za-z_]+\"")
string(REGEX MATCH "kiwi_udp = [A-Za-z_.]+:[A-Za-z_]+" _kiwi_py_entry "${_kiwi_py_entry}")
if(NOT _kiwi_py_entry)
  message(FATAL_ERROR "setup.py: no \"kiwi_udp = module:Class\" entry point in can.interface")
endif()
set(_kiwi_egg_info
  ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_PYTHON_DESTINATION}/${PROJECT_NAME}-${${PROJECT_NAME}_VERSION}.egg-info)
file(WRITE ${_kiwi_egg_info}/PKG-INFO
  "Metadata-Version: 1.1\nName: ${PROJECT_NAME}\nVersion: ${${PROJECT_NAME}_VERSION}\n")
file(WRITE ${_kiwi_egg_info}/entry_points.txt "[can.interface]\n${_kiwi_py_entry}\n")
