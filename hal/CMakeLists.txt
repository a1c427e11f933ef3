add_library(aware_hal STATIC linux/monotonic_clock.cpp)
target_link_libraries(aware_hal PUBLIC aware_core)
