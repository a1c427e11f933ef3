add_library(aware_board_common STATIC common/stack.cpp common/options.cpp)
target_link_libraries(aware_board_common PUBLIC aware_tasks aware_hal)

# Flight recordings (board/record): MCAP written from its specification, the stack's inputs and outputs
# as JSON channels, and the boards' queue to a writer thread that keeps file I/O, encoding and their
# allocations out of the cycle (the cycle only copies into a ring sized at start-up).
add_library(aware_board_record STATIC record/mcap_writer.cpp record/mcap_reader.cpp record/json.cpp
            record/recorder.cpp record/record_queue.cpp)
find_package(Threads REQUIRED)
target_link_libraries(aware_board_record PUBLIC aware_board_common Threads::Threads)

# SIL: the stack on a lockstep clock that a simulator sets (tools/sil flies it; board/ never
# depends on tools/).
add_library(aware_board_sil STATIC sil/sil_board.cpp)
target_link_libraries(aware_board_sil PUBLIC aware_board_common)

# HIL: the executive alone, every input and output over CAN (udp multicast or SocketCAN).
add_library(aware_board_hil STATIC hil/hil.cpp hil/odometry_path.cpp)
target_link_libraries(aware_board_hil PUBLIC aware_board_common aware_board_record aware_hal_can)
add_executable(aware-hil hil/main.cpp)
target_link_libraries(aware-hil PRIVATE aware_board_hil)

# Flight computer (Intel N305 class; build with the n305 preset for x86-64-v3 + AVX-VNNI).
add_library(aware_fc_config STATIC fc-n305/fc_config.cpp)
target_link_libraries(aware_fc_config PUBLIC aware_board_common)
add_executable(aware-fc fc-n305/main.cpp fc-n305/rt_setup.cpp)
target_link_libraries(aware-fc PRIVATE aware_board_hil aware_fc_config)
