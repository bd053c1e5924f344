airhockey_add_library(airhockey_constraints
  SOURCES src/airhockey_constraints.cpp
  PUBLIC_LIBS airhockey::atacom airhockey::iiwa_kinematics airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(airhockey_constraints_test SOURCES test/airhockey_constraints_test.cpp
    LIBS airhockey::airhockey_constraints LABELS unit TIMEOUT 60)
  airhockey_add_test(airhockey_closed_loop_test SOURCES test/closed_loop_test.cpp
    LIBS airhockey::airhockey_constraints LABELS unit slow TIMEOUT 600)
endif()
