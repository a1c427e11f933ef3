add_executable(aware aware/main.cpp aware/footprint.cpp)
target_link_libraries(aware PRIVATE aware_board_common)
target_include_directories(aware PRIVATE ${PROJECT_SOURCE_DIR})
