# Vehicle and sensor models, default weights and bounds, the trained policy and the CAN message set.
add_library(aware_models INTERFACE)
target_link_libraries(aware_models INTERFACE aware_core)
