catkin_add_gtest(kiwi_design_cli_test test_kiwi_design_cli.cpp)
catkin_add_gtest(kiwi_design_outputs_test test_kiwi_design_outputs.cpp)
foreach(_t kiwi_design_cli_test kiwi_design_outputs_test)
  target_compile_definitions(${_t} PRIVATE
    KIWI_DESIGN_BIN="$<TARGET_FILE:kiwi_design>"
    KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(${_t} Eigen3::Eigen GTest::gtest_main)
  add_dependencies(${_t} kiwi_design)
endforeach()
