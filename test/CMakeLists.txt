# Tests, one folder per concern of src/ (plus support/, the helpers they share; bags/, the
# recorded bags; fuzz/, the libFuzzer targets, a standalone clang build run by scripts/fuzz.sh;
# install/, the install-space test run by scripts/install_test.sh). Included only with
# CATKIN_ENABLE_TESTING.
find_package(rostest REQUIRED)
include_directories(${CMAKE_CURRENT_SOURCE_DIR})
# Every test finds the package's files (config/, test/bags/ …) in the source tree.
add_compile_definitions(KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
file(MAKE_DIRECTORY ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME})

add_subdirectory(firmware)
add_subdirectory(core)
add_subdirectory(estimation)
add_subdirectory(urdf_model)
add_subdirectory(can)
add_subdirectory(master)
add_subdirectory(loop)
add_subdirectory(node)
add_subdirectory(sim)
add_subdirectory(world)
add_subdirectory(planners)
add_subdirectory(phase_space)
add_subdirectory(design)
add_subdirectory(faults)
add_subdirectory(cli)
