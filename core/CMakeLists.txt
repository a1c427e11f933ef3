add_library(aware_core STATIC perf_counter.cpp cycle_guard.cpp)
target_link_libraries(aware_core PUBLIC aware_embedded_flags)
