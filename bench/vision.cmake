# Vision and estimator benchmarks: detection time (ROI / full frame), filter update time, and the
# accuracy of the whole chain over a simulated minute of play (docs/vision.md).
if(TARGET airhockey::vision AND TARGET airhockey::estimator AND TARGET airhockey::physics)
  add_executable(bench_vision ${CMAKE_CURRENT_LIST_DIR}/vision/bench_vision.cpp)
  target_link_libraries(bench_vision PRIVATE airhockey::vision airhockey::estimator airhockey::physics
    airhockey_warnings)
endif()
