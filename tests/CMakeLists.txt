# aware_add_test(NAME LABELS l1 [l2 ...] SOURCES s1 [s2 ...] [LIBS lib ...])
# One executable per name; Catch2's discovery registers every test case with ctest, labelled.
function(aware_add_test name)
  cmake_parse_arguments(T "" "" "LABELS;SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE Catch2::Catch2WithMain ${T_LIBS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # --warn NoTests: a ctest entry whose name does not select its test case fails instead of
  # passing with nothing run (a ';' or '[' in a test name used to do exactly that).
  catch_discover_tests(${name} TEST_PREFIX "${name}: " TEST_LIST ${name}_TESTS EXTRA_ARGS --warn NoTests)
  # Catch2 2.13 passes PROPERTIES through a command line that splits lists, so a test with two
  # labels would lose the second; label the discovered tests in a ctest include file instead.
  set(label_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  file(WRITE ${label_file} "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${T_LABELS}\" SKIP_RETURN_CODE 77)\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${label_file})
endfunction()

add_library(aware_test_support INTERFACE)
target_link_libraries(aware_test_support INTERFACE aware_core aware_hal)
target_include_directories(aware_test_support INTERFACE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)

aware_add_test(test_containers LABELS unit SOURCES core/test_containers.cpp LIBS aware_core)
aware_add_test(test_parse LABELS unit fault SOURCES core/test_parse.cpp LIBS aware_core)
aware_add_test(test_perf_counter LABELS unit timing SOURCES core/test_perf_counter.cpp LIBS aware_core)
aware_add_test(test_scheduling LABELS unit SOURCES core/test_scheduling.cpp LIBS aware_test_support)
aware_add_test(test_deadline LABELS timing SOURCES core/test_deadline.cpp LIBS aware_test_support)
aware_add_test(test_clocks LABELS unit SOURCES hal/test_clocks.cpp LIBS aware_hal)
aware_add_test(test_static_memory LABELS unit SOURCES hal/test_static_memory.cpp LIBS aware_hal)
aware_add_test(test_health LABELS unit fault SOURCES tasks/health/test_health.cpp LIBS aware_tasks)
aware_add_test(test_board_stack LABELS unit SOURCES board/test_stack.cpp LIBS aware_board_common)

# Counting allocators replace malloc and operator new; sanitizers replace them too, so this one is
# built only without sanitizers.
if(NOT AWARE_SANITIZE)
  aware_add_test(test_nomalloc LABELS nomalloc SOURCES core/test_nomalloc.cpp
                 LIBS aware_test_support aware_board_common aware_alloc_counter)
  aware_add_test(test_policy_nomalloc LABELS policy nomalloc SOURCES tasks/policy/test_policy_nomalloc.cpp
                 LIBS aware_quantize aware_alloc_counter)
  aware_add_test(test_mpc_nomalloc LABELS mpc nomalloc SOURCES tasks/mpc/test_mpc_nomalloc.cpp
                 LIBS aware_tasks aware_alloc_counter)
endif()

aware_add_test(test_mpc_solver LABELS mpc SOURCES tasks/mpc/test_mpc_solver.cpp LIBS aware_tasks)
aware_add_test(test_mpc_task LABELS mpc SOURCES tasks/mpc/test_mpc_task.cpp LIBS aware_tasks)

# Tests on the shared data (../shared: reference MPC problem, real maps). Registered only where
# that folder exists, so a checkout without it still builds and tests the rest.
set(AWARE_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH "The shared data folder (bench, maps)")
if(EXISTS "${AWARE_SHARED_DIR}/bench/mpc-reference-n30.csv")
  aware_add_test(test_mpc_reference LABELS mpc SOURCES tasks/mpc/test_mpc_reference.cpp LIBS aware_tools_bench)
  target_compile_definitions(test_mpc_reference PRIVATE AWARE_SHARED_DIR="${AWARE_SHARED_DIR}")
else()
  message(WARNING "${AWARE_SHARED_DIR} not found: the reference-data tests are not built")
endif()

aware_add_test(test_panorama LABELS perception SOURCES tasks/panorama/test_panorama.cpp LIBS aware_tasks)
aware_add_test(test_observability LABELS perception SOURCES tasks/observability/test_observability.cpp
               LIBS aware_tasks)

aware_add_test(test_sfc LABELS sfc SOURCES tasks/sfc/test_sfc.cpp LIBS aware_tasks)
aware_add_test(test_sfc_obstacles LABELS sfc unit SOURCES tasks/sfc/test_obstacles.cpp LIBS aware_tasks)

aware_add_test(test_map_io LABELS sim fault SOURCES sim/test_map_io.cpp LIBS aware_sim)
aware_add_test(test_lidar LABELS sim SOURCES sim/test_lidar.cpp LIBS aware_sim)
aware_add_test(test_vehicle LABELS sim SOURCES sim/test_vehicle.cpp LIBS aware_sim)
aware_add_test(test_scenes LABELS sim SOURCES sim/test_scenes.cpp LIBS aware_sim)
aware_add_test(test_realism LABELS sim unit SOURCES sim/test_realism.cpp LIBS aware_sim)
if(EXISTS "${AWARE_SHARED_DIR}/maps/mine_drift_jinchuan.pcd")
  target_compile_definitions(test_map_io PRIVATE AWARE_SHARED_DIR="${AWARE_SHARED_DIR}")
  target_compile_definitions(test_scenes PRIVATE AWARE_SHARED_DIR="${AWARE_SHARED_DIR}")
endif()

aware_add_test(test_eval LABELS sim SOURCES sim/test_eval.cpp LIBS aware_eval)
aware_add_test(test_stats LABELS unit SOURCES eval/test_stats.cpp LIBS aware_eval)
# The comparison suite: deterministic over --jobs, shards + merge = one run; and the same through a
# one-node Slurm cluster started for the test (skipped where its daemons cannot start).
if(AWARE_SANITIZE)
  set(accuracy_suite_seconds 2)  # the same checks on shorter flights
else()
  set(accuracy_suite_seconds 5)
endif()
add_test(NAME "aware bench accuracy: --jobs 1 = --jobs 2, shards + merge = unsharded"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sim/accuracy_suite.sh $<TARGET_FILE:aware> ${CMAKE_CURRENT_BINARY_DIR}/accuracy_suite
                 ${accuracy_suite_seconds})
set_tests_properties("aware bench accuracy: --jobs 1 = --jobs 2, shards + merge = unsharded" PROPERTIES LABELS "sim"
                     TIMEOUT 300)
if(NOT AWARE_SANITIZE)  # the same bench code runs under the sanitizers in the test above
  add_test(NAME "cluster: a four-shard suite through sbatch on a one-node Slurm cluster"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster/test_slurm.sh $<TARGET_FILE:aware> ${CMAKE_CURRENT_BINARY_DIR}/slurm_cluster)
  set_tests_properties("cluster: a four-shard suite through sbatch on a one-node Slurm cluster" PROPERTIES
                       LABELS "cluster" SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 300)
endif()
aware_add_test(test_sil LABELS sim SOURCES board/test_sil.cpp LIBS aware_sil_flight aware_quantize)
if(EXISTS "${AWARE_SHARED_DIR}/maps/mine_drift_jinchuan.pcd")
  target_compile_definitions(test_sil PRIVATE AWARE_SHARED_DIR="${AWARE_SHARED_DIR}")
endif()
# Recording and replay: MCAP and its JSON, then a flight recorded and replayed through the command line.
aware_add_test(test_mcap LABELS unit fault SOURCES board/test_mcap.cpp LIBS aware_board_record)
add_test(NAME "aware replay: a --clock sim recording replays bit for bit, a truncated one up to its last chunk"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sim/replay.sh $<TARGET_FILE:aware> ${CMAKE_CURRENT_BINARY_DIR}/replay)
set_tests_properties("aware replay: a --clock sim recording replays bit for bit, a truncated one up to its last chunk"
                     PROPERTIES LABELS "sim" TIMEOUT 300 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
# The command line: a bad flag is exit status 2 with one line on stderr.
add_test(NAME "aware_cli: bad flags exit with status 2"
         COMMAND sh -c "for c in 'sim --bogus' 'scenes --bogus' 'render --scene moon --out /tmp/x.pcd' 'bench sim --frames 0' 'bench lio --bogus' 'bench policy --bogus' 'bench timing --frames 0' 'quantize --bogus' 'train --bogus' 'train --out /tmp/aware_cli_t --scenes moon' 'train --out /tmp/aware_cli_t --alpha 1,2' 'can load --bogus' 'can dump --can serial:x' 'can send --can udp 12345#00' 'quantize --in /nonexistent.f32 --out /tmp/x.int8 --synthetic 3' 'sim --scene tunnel --method aware --policy /nonexistent.int8 --duration 1 --out /tmp/aware_cli_x' 'replay --bogus' 'replay /nonexistent.mcap --out /tmp/aware_cli_r' 'replay ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt --out /tmp/aware_cli_r'; do $<TARGET_FILE:aware> $c 2>/dev/null; test $? -eq 2 || exit 1; done")
set_tests_properties("aware_cli: bad flags exit with status 2" PROPERTIES LABELS "sim;fault")

aware_add_test(test_lio LABELS lio SOURCES tasks/lio/test_lio.cpp LIBS aware_eval)
if(EXISTS "${AWARE_SHARED_DIR}/maps/mine_drift_jinchuan.pcd")
  target_compile_definitions(test_lio PRIVATE AWARE_SHARED_DIR="${AWARE_SHARED_DIR}")
endif()
if(NOT AWARE_SANITIZE)
  aware_add_test(test_lio_nomalloc LABELS lio nomalloc SOURCES tasks/lio/test_lio_nomalloc.cpp
                 LIBS aware_eval aware_alloc_counter)
endif()

# The PPO trainer: its pieces with known answers, and a short training run through the command
# line that aware quantize and aware sim then use.
aware_add_test(test_ppo LABELS policy SOURCES train/test_ppo.cpp LIBS aware_train)
if(AWARE_SANITIZE)
  set(train_smoke_rollout 32)  # the same checks on half the flying
else()
  set(train_smoke_rollout 64)
endif()
add_test(NAME "aware_train: a short run trains, resumes, quantizes and flies"
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/train/train_smoke.sh $<TARGET_FILE:aware> ${CMAKE_CURRENT_BINARY_DIR}/train_smoke
                 ${train_smoke_rollout})
set_tests_properties("aware_train: a short run trains, resumes, quantizes and flies" PROPERTIES LABELS "policy;sim")

# The shipped policy decodes with this build's network and flies.
add_test(NAME "aware_sim: the shipped policy models/policy/aware.int8 loads and flies"
         COMMAND sh -c "$<TARGET_FILE:aware> sim --scene building --method aware --seed 3 --duration 5 --clock sim --out ${CMAKE_CURRENT_BINARY_DIR}/shipped_policy > /dev/null && grep -q '\"policy_inferences\": [1-9]' ${CMAKE_CURRENT_BINARY_DIR}/shipped_policy/metrics.json && grep -q '\"diverged\": false' ${CMAKE_CURRENT_BINARY_DIR}/shipped_policy/metrics.json"
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties("aware_sim: the shipped policy models/policy/aware.int8 loads and flies" PROPERTIES LABELS "policy;sim")

aware_add_test(test_int8_kernels LABELS policy SOURCES tasks/policy/test_int8_kernels.cpp LIBS aware_tasks)
aware_add_test(test_policy_mlp LABELS policy SOURCES tasks/policy/test_mlp.cpp LIBS aware_quantize)
aware_add_test(test_policy_task LABELS policy fault SOURCES tasks/policy/test_policy_task.cpp LIBS aware_quantize)
aware_add_test(test_weight_rule LABELS policy unit SOURCES tasks/policy/test_weight_rule.cpp LIBS aware_tasks)

# CAN: the HAL backends, the decoder's fuzz target on its corpus, and interop with Debian's
# python3-can (a second, independent implementation of the udp_multicast bus).
aware_add_test(test_can LABELS unit fault SOURCES hal/test_can.cpp LIBS aware_hal_can)
target_compile_definitions(test_can PRIVATE AWARE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
aware_add_test(test_can_messages LABELS unit fault SOURCES models/test_can_messages.cpp LIBS aware_models)
target_compile_definitions(test_can_messages PRIVATE AWARE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Fuzz targets (tests/fuzz): each defines LLVMFuzzerTestOneInput. With g++ they link a driver that
# replays the corpus plus MUTATIONS seeded mutations in all (the `fuzz` label); configured with
# -DAWARE_LIBFUZZER=ON under clang they link libFuzzer instead (tools/fuzz runs the campaigns).
option(AWARE_LIBFUZZER "build the fuzz targets with clang's libFuzzer" OFF)
function(aware_add_fuzz name corpus mutations)
  add_executable(${name} fuzz/${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(AWARE_LIBFUZZER)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    set(run ${name} -runs=${mutations} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${corpus})
  else()
    target_sources(${name} PRIVATE fuzz/fuzz_driver.cpp)
    set(run ${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${corpus} ${mutations})
  endif()
  add_test(NAME "fuzz: ${name} on its corpus and fresh mutations" COMMAND ${run}
           WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set_tests_properties("fuzz: ${name} on its corpus and fresh mutations" PROPERTIES LABELS "fuzz;fault" TIMEOUT 120)
endfunction()
aware_add_fuzz(fuzz_udp_frame udp_frame 120000 aware_hal_can)
aware_add_fuzz(fuzz_map map 140000 aware_sim)
aware_add_fuzz(fuzz_policy policy 1000 aware_tasks)
aware_add_fuzz(fuzz_files files 6000 aware_quantize aware_sim)
aware_add_fuzz(fuzz_sector sector 120000 aware_models)
aware_add_fuzz(fuzz_fc_config fc_config 20000 aware_fc_config)
aware_add_fuzz(fuzz_mcap mcap 20000 aware_board_record)
# The official MCAP implementation (npm @mcap/core, installed by tools/test) reads our recordings,
# and writes one our replay must reproduce bit for bit.
add_test(NAME "interop: @mcap/core reads aware sim --record, aware replay replays its copy"
         COMMAND sh -c "command -v node >/dev/null || { echo 'SKIP: node is not installed (tools/test installs it)'; exit 77; }; exec node \"$0\" \"$1\" \"$2\""
                 ${CMAKE_CURRENT_SOURCE_DIR}/interop/test_mcap_node.js $<TARGET_FILE:aware> ${CMAKE_CURRENT_BINARY_DIR}/mcap_interop)
set_tests_properties("interop: @mcap/core reads aware sim --record, aware replay replays its copy" PROPERTIES
                     LABELS "interop" SKIP_RETURN_CODE 77 TIMEOUT 300
                     ENVIRONMENT "NODE_PATH=${CMAKE_CURRENT_SOURCE_DIR}/interop/node_modules")
add_test(NAME "interop: python3-can udp_multicast <-> aware can"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/interop/test_python_can.py $<TARGET_FILE:aware>)
set_tests_properties("interop: python3-can udp_multicast <-> aware can" PROPERTIES LABELS "interop" SKIP_RETURN_CODE 77
                     RUN_SERIAL TRUE)

# HIL: aware-hil and aware hil-bridge as two processes over the UDP CAN backend (real time).
foreach(mode clean faults mount fc)
  add_test(NAME "hil: two processes over udp multicast (${mode})"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hil/test_hil.py ${CMAKE_BINARY_DIR}/bin ${mode})
  set_tests_properties("hil: two processes over udp multicast (${mode})" PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
                       TIMEOUT 300)
endforeach()
set_tests_properties("hil: two processes over udp multicast (clean)" PROPERTIES LABELS "hil")
set_tests_properties("hil: two processes over udp multicast (faults)" PROPERTIES LABELS "hil;fault")
set_tests_properties("hil: two processes over udp multicast (mount)" PROPERTIES LABELS "hil")
set_tests_properties("hil: two processes over udp multicast (fc)" PROPERTIES LABELS "hil;timing")
add_test(NAME "hil: ODOMETRY over udp multicast while the executive runs (bench timing)"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hil/test_hil.py ${CMAKE_BINARY_DIR}/bin bench)
set_tests_properties("hil: ODOMETRY over udp multicast while the executive runs (bench timing)" PROPERTIES
                     SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 300 LABELS "hil;timing")

# The flight board's configuration: bad keys, values and files are refused with one line (exit 2);
# the printed defaults parse back; the jitter measurement runs (its figures are reported, not
# asserted).
add_test(NAME "aware-fc: configuration errors exit with status 2"
         COMMAND sh -c "b=$<TARGET_FILE:aware-fc>; for c in 'bogus=1' 'cpu=abc' 'cpu=1.5' 'priority=200' 'priority=' 'duration=nan' 'lock_memory=maybe' 'sensor=velodyne' 'method=static:1e9' 'method=bogus' 'observability=flat_gain=2' 'observability=bogus=1' '--config /nonexistent.conf' '--config /tmp' 'noequals'; do $b $c >/dev/null 2>&1; test $? -eq 2 || exit 1; done; $b --print-config > /tmp/aware_fc_test.conf && $b --config /tmp/aware_fc_test.conf --jitter 0.2 cpu=-1 priority=0 lock_memory=false | grep -q latency_us_p99")
set_tests_properties("aware-fc: configuration errors exit with status 2" PROPERTIES LABELS "unit;fault")
add_test(NAME "aware-fc: an error names the file, line, key and bad value; a NUL byte is refused"
         COMMAND sh -c "b=$<TARGET_FILE:aware-fc>; d=$(mktemp -d); printf 'cpu = 1\\npriority = 2x\\n' > $d/a.conf; $b --config $d/a.conf --print-config 2> $d/err; test $? -eq 2 && grep -qF \"$d/a.conf:2: priority must be an integer in [0, 99], got '2x'\" $d/err && printf 'method = static:5\\0000\\n' > $d/n.conf && ! $b --config $d/n.conf --print-config 2> $d/err2 && grep -q 'NUL byte' $d/err2 && $b method=fixed-fast cpu=-1 --print-config | grep -q '^method = fixed-fast$'; r=$?; rm -rf $d; exit $r")
set_tests_properties("aware-fc: an error names the file, line, key and bad value; a NUL byte is refused" PROPERTIES LABELS "unit;fault")
add_test(NAME "aware-fc: the observability options are read and echoed by print-config"
         COMMAND sh -c "b=$<TARGET_FILE:aware-fc>; $b 'observability=rotation_prior_rad=0.002,unknown_prior_isotropic=0.5' cpu=-1 --print-config | grep -qx 'observability = rotation_prior_rad=0.002,unknown_prior_isotropic=0.5' && $b --print-config | grep -q '^observability = default$'")
set_tests_properties("aware-fc: the observability options are read and echoed by print-config" PROPERTIES LABELS "unit")
