# The safety layer's logic (no DDS): ATACOM in the loop, action filter, modes, guards.
airhockey_add_library(safety
  SOURCES src/safety_config.cpp src/action_path.cpp src/command_timing.cpp src/safety_controller.cpp
  PUBLIC_LIBS airhockey::airhockey_constraints airhockey::atacom airhockey::observation airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(safety_controller_test SOURCES test/safety_controller_test.cpp
    LIBS airhockey::safety LABELS unit TIMEOUT 120)
  airhockey_add_test(safety_action_path_test SOURCES test/action_path_test.cpp
    LIBS airhockey::safety LABELS unit TIMEOUT 120)
  if(TARGET airhockey_physics)
    airhockey_add_test(safety_command_timing_test SOURCES test/command_timing_test.cpp
      LIBS airhockey::safety airhockey::physics LABELS unit TIMEOUT 300)
    airhockey_add_test(safety_sim_loop_test SOURCES test/safety_sim_loop_test.cpp
      LIBS airhockey::safety airhockey::physics LABELS unit TIMEOUT 300)
  endif()
endif()
