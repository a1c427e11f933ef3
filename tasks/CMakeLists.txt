# One folder per task; each becomes part of one library that boards link.
add_library(aware_tasks STATIC health/health.cpp mpc/mpc.cpp observability/observability.cpp
            policy/int8_kernels.cpp policy/mlp.cpp policy/policy_file.cpp policy/state_encoding.cpp
            policy/policy.cpp)
target_link_libraries(aware_tasks PUBLIC aware_core aware_models)
