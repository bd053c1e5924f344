# The learner's observation layout and the action low-pass filter (no dependencies): shared by the
# hitting task, the estimator and the safety layer.
airhockey_add_library(observation SOURCES src/observation.cpp)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(observation_test SOURCES test/observation_test.cpp
    LIBS airhockey::observation LABELS unit TIMEOUT 30)
endif()
