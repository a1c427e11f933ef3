# Tools may allocate; they are not part of the onboard cycle.
add_library(aware_alloc_counter STATIC alloc/alloc_counter.cpp)
target_link_libraries(aware_alloc_counter PUBLIC aware_core)

add_library(aware_tools_bench STATIC bench/mpc_reference.cpp bench/mpc_reference_plain.cpp bench/mpc_reference_augmented.cpp)

# Post-training quantisation of the policy (GPTQ, bias correction, calibrated ranges).
add_library(aware_quantize STATIC quantize/quantize.cpp quantize/states_io.cpp)
target_link_libraries(aware_quantize PUBLIC aware_tasks)
target_link_libraries(aware_tools_bench PUBLIC aware_tasks)

# The simulator: map files, procedural scenes, LiDAR rendering, vehicle, IMU, pilots, planner.
add_library(aware_sim STATIC sim/map_io.cpp sim/scenes.cpp sim/lidar.cpp sim/vehicle.cpp sim/pilot.cpp
            sim/planner.cpp sim/world.cpp sim/realism.cpp)
target_link_libraries(aware_sim PUBLIC aware_tasks liblzf::liblzf)

# The HIL rig side (aware hil-bridge): the simulator paced in real time, over CAN.
add_library(aware_hil STATIC hil/bridge.cpp)
target_link_libraries(aware_hil PUBLIC aware_sim aware_eval aware_hal_can)

# Evaluation: APE with Umeyama alignment, drift rate, relative error (evo's definitions).
add_library(aware_eval STATIC eval/trajectory_eval.cpp eval/lio_flight.cpp eval/stats.cpp)
target_link_libraries(aware_eval PUBLIC aware_sim aware_board_common)

# A closed-loop SIL flight: the simulated world around the SIL board, evaluated (aware sim, aware-sil).
add_library(aware_sil_flight STATIC sil/flight.cpp sil/trace.cpp)
target_link_libraries(aware_sil_flight PUBLIC aware_board_sil aware_sim aware_eval aware_quantize aware_board_record)
add_library(aware_replay STATIC replay/replay.cpp)
target_link_libraries(aware_replay PUBLIC aware_sil_flight)
add_executable(aware-sil sil/main.cpp)
target_link_libraries(aware-sil PRIVATE aware_sil_flight)

# The PPO trainer (aware train): float networks with hand-written gradients, worker processes
# flying the SIL board.
add_library(aware_train STATIC train/ppo.cpp train/reward.cpp train/trainer.cpp)
target_link_libraries(aware_train PUBLIC aware_sil_flight aware_eval aware_quantize)

add_executable(aware aware/main.cpp aware/train.cpp aware/footprint.cpp bench/bench.cpp bench/bench_mpc.cpp
               bench/bench_perception.cpp
               bench/bench_sim.cpp bench/bench_lio.cpp bench/bench_accuracy.cpp bench/accuracy_suite.cpp bench/accuracy_report.cpp bench/accuracy_slurm.cpp bench/bench_policy.cpp bench/bench_timing.cpp bench/odometry_bus.cpp bench/bench_can.cpp bench/bench_reward.cpp aware/scenes.cpp aware/sim.cpp
               aware/plot.cpp aware/quantize.cpp aware/can.cpp aware/hil_bridge.cpp aware/replay.cpp)
target_link_libraries(aware PRIVATE aware_board_common aware_sil_flight aware_tools_bench aware_sim aware_eval
                      aware_quantize aware_hal_can aware_hil aware_train aware_replay aware_board_hil)
get_filename_component(AWARE_SHARED_ABS "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
target_compile_definitions(aware PRIVATE AWARE_SHARED_DIR="${AWARE_SHARED_ABS}" AWARE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(NOT AWARE_SANITIZE)
  target_link_libraries(aware PRIVATE aware_alloc_counter)
else()
  target_sources(aware PRIVATE alloc/alloc_counter_sanitizer.cpp)
endif()
