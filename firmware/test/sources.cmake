# The firmware's host tests (GoogleTest), relative to this folder: run by the standalone
# build (firmware/CMakeLists.txt) and by the catkin package (test/firmware/CMakeLists.txt).
# ../tools/eds_writer.cpp is the EDS/markdown writer the EdsFile tests compare the committed
# files with.
set(KIWI_FIRMWARE_TEST_SOURCES
  test_protocol.cpp
  test_servo_states.cpp
  test_servo_faults.cpp
  test_servo_control.cpp
  test_servo_force_budget.cpp
  test_sdo_codec.cpp
  test_sdo_server.cpp
  test_eds.cpp
  ../tools/eds_writer.cpp
)
