# Safety layer: latency benchmark of the airhockey-safety process and the in-process experiments.
if(TARGET airhockey_safety AND TARGET airhockey_physics)
  find_package(CLI11 REQUIRED)
  add_executable(safety_experiments ${CMAKE_SOURCE_DIR}/bench/safety/safety_experiments.cpp)
  target_include_directories(safety_experiments PRIVATE ${CMAKE_SOURCE_DIR}/common/safety/test)
  target_link_libraries(safety_experiments PRIVATE airhockey::safety airhockey::physics CLI11::CLI11
    airhockey_warnings)
endif()

if(TARGET airhockey_launcher)
  add_executable(safety_latency_bench ${CMAKE_SOURCE_DIR}/bench/safety/safety_latency_bench.cpp)
  target_link_libraries(safety_latency_bench PRIVATE airhockey::launcher CLI11::CLI11 airhockey_warnings)
  target_compile_definitions(safety_latency_bench PRIVATE AIRHOCKEY_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
    AIRHOCKEY_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()

# A policy (exported by airhockey-pretrain) or a scripted action under the action path: the largest
# constraint values per row and the split of their change per period (plan / lag / tracking /
# curvature).
if(TARGET airhockey_hitting_task AND TARGET airhockey_sac)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
  find_package(CLI11 REQUIRED)
  add_executable(policy_constraint_probe ${CMAKE_SOURCE_DIR}/bench/safety/policy_constraint_probe.cpp)
  target_link_libraries(policy_constraint_probe PRIVATE airhockey::hitting_task airhockey::sac
    airhockey::airhockey_constraints airhockey::atacom CLI11::CLI11 Eigen3::Eigen airhockey_warnings)
  target_compile_definitions(policy_constraint_probe PRIVATE AIRHOCKEY_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()

# One safety::ActionPath::map_action per rule (Google Benchmark).
if(TARGET airhockey_safety)
  find_package(benchmark REQUIRED)
  add_executable(action_path_bench ${CMAKE_SOURCE_DIR}/bench/safety/action_path_bench.cpp)
  target_link_libraries(action_path_bench PRIVATE airhockey::safety airhockey::airhockey_constraints
    benchmark::benchmark airhockey_warnings)
endif()
