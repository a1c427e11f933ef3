add_library(aware_hal STATIC linux/monotonic_clock.cpp linux/static_memory.cpp)
target_link_libraries(aware_hal PUBLIC aware_core)

# CAN: SocketCAN and UDP multicast (python-can's wire format, msgpack-cxx from Debian's
# libmsgpack-cxx-dev, used header-only without Boost).
find_path(AWARE_MSGPACK_INCLUDE msgpack.hpp)
if(NOT AWARE_MSGPACK_INCLUDE)
  message(FATAL_ERROR "msgpack.hpp not found: install Debian's libmsgpack-cxx-dev (tools/test does)")
endif()
add_library(aware_hal_can STATIC can/udp_multicast.cpp can/socketcan.cpp can/open_bus.cpp)
target_include_directories(aware_hal_can PRIVATE ${AWARE_MSGPACK_INCLUDE})
target_compile_definitions(aware_hal_can PRIVATE MSGPACK_NO_BOOST=1)
# msgpack-cxx is written with exceptions; only the UDP backend (a bench transport, polled outside
# the cycles) is built with them, and it catches everything at its boundary.
set_source_files_properties(can/udp_multicast.cpp PROPERTIES COMPILE_OPTIONS "-fexceptions")
target_link_libraries(aware_hal_can PUBLIC aware_core)

