// Own main so the tests link against GTest::gtest alone, whichever way
// (catkin's source build or the system package) GoogleTest was found.
#include <gtest/gtest.h>

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
