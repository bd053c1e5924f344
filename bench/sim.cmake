# Simulator benchmarks: in-process control steps per second, camera rendering time per frame.
if(TARGET airhockey::physics)
  add_executable(bench_sim ${CMAKE_CURRENT_LIST_DIR}/sim/bench_sim.cpp)
  target_link_libraries(bench_sim PRIVATE airhockey::physics benchmark::benchmark airhockey_warnings)
endif()
