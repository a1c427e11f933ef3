# Tools may allocate; they are not part of the onboard cycle.
add_library(aware_alloc_counter STATIC alloc/alloc_counter.cpp)
target_link_libraries(aware_alloc_counter PUBLIC aware_core)

add_library(aware_tools_bench STATIC bench/mpc_reference.cpp)
target_link_libraries(aware_tools_bench PUBLIC aware_tasks)

add_executable(aware aware/main.cpp aware/footprint.cpp bench/bench.cpp bench/bench_mpc.cpp
               bench/bench_perception.cpp)
target_link_libraries(aware PRIVATE aware_board_common aware_tools_bench)
if(NOT AWARE_SANITIZE)
  target_link_libraries(aware PRIVATE aware_alloc_counter)
else()
  target_sources(aware PRIVATE alloc/alloc_counter_sanitizer.cpp)
endif()
