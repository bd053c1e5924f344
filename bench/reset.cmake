# The PA10 reset in process, many in a row (reset_sequencer + physics + the estimator's puck filter).
if(TARGET airhockey_reset_sequencer AND TARGET airhockey_physics AND TARGET airhockey_estimator)
  find_package(CLI11 REQUIRED)
  add_executable(reset_probe ${CMAKE_SOURCE_DIR}/bench/reset/reset_probe.cpp)
  target_link_libraries(reset_probe PRIVATE airhockey::reset_sequencer airhockey::physics airhockey::estimator
    airhockey::config CLI11::CLI11 airhockey_warnings)
  target_compile_definitions(reset_probe PRIVATE AIRHOCKEY_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
