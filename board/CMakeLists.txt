add_library(aware_board_common STATIC common/stack.cpp)
target_link_libraries(aware_board_common PUBLIC aware_tasks aware_hal)
