# One folder per task; each becomes part of one library that boards link.
add_library(aware_tasks STATIC health/health.cpp mpc/mpc.cpp observability/observability.cpp
            policy/int8_kernels.cpp policy/mlp.cpp policy/policy_file.cpp policy/state_encoding.cpp
            policy/policy.cpp)
target_link_libraries(aware_tasks PUBLIC aware_core aware_models)
# The int8 GEMV per instruction set, each file with its own target flags (run-time dispatch).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_sources(aware_tasks PRIVATE policy/int8_kernels_avx2.cpp policy/int8_kernels_vnni.cpp)
  set_source_files_properties(policy/int8_kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
  set_source_files_properties(policy/int8_kernels_vnni.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mavxvnni")
endif()
