# kiwi_can's sources, relative to this folder: for src/can/CMakeLists.txt and for the fuzzers'
# standalone build (test/fuzz/CMakeLists.txt), which compiles them with sanitizers.
set(KIWI_CAN_SOURCES
  transport.cpp
  can_fd_frame.cpp
  udp_bus_transport.cpp
  socketcan_transport.cpp
  in_process_bus.cpp
  wire_model.cpp
  fd_framing_transport.cpp
)
