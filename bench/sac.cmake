# SAC learner benchmarks: gradient steps per second (batch 64, obs 33, act 7, 128-128-128) and
# action latency. Run: build/bin/bench_sac --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
if(TARGET airhockey::sac)
  add_executable(bench_sac ${CMAKE_CURRENT_LIST_DIR}/sac/bench_sac.cpp)
  target_link_libraries(bench_sac PRIVATE airhockey::sac benchmark::benchmark airhockey_warnings)
endif()
