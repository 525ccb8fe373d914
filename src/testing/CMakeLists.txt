# Test doubles of the CAN transport: a scripted transport (expected frames and replies)
# and a fault-injecting decorator (bus-off, send errors). Linked by tests only.
add_library(kiwi_testing
  scripted_transport.cpp
  fault_injecting_transport.cpp
)
target_link_libraries(kiwi_testing PUBLIC kiwi_can)
