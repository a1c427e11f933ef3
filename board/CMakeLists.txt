add_library(aware_board_common STATIC common/stack.cpp)
target_link_libraries(aware_board_common PUBLIC aware_tasks aware_hal)

# SIL: the stack in lockstep with the simulator (a host board; it may use the tools' libraries).
add_library(aware_board_sil STATIC sil/sil.cpp)
target_link_libraries(aware_board_sil PUBLIC aware_board_common aware_sim aware_eval aware_quantize)
add_executable(aware-sil sil/main.cpp)
target_link_libraries(aware-sil PRIVATE aware_board_sil)

# HIL: the executive alone, every input and output over CAN (udp multicast or SocketCAN).
add_library(aware_board_hil STATIC hil/hil.cpp)
target_link_libraries(aware_board_hil PUBLIC aware_board_common aware_hal_can)
add_executable(aware-hil hil/main.cpp)
target_link_libraries(aware-hil PRIVATE aware_board_hil)

# Flight computer (Intel N305 class; build with the n305 preset for x86-64-v3 + AVX-VNNI).
add_executable(aware-fc fc-n305/main.cpp fc-n305/rt_setup.cpp)
target_link_libraries(aware-fc PRIVATE aware_board_hil)
