# Puck Kalman filter and world-state assembly (Eigen; no DDS).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

airhockey_add_library(estimator
  SOURCES src/puck_filter.cpp src/world_state.cpp
  PUBLIC_LIBS Eigen3::Eigen airhockey::iiwa_kinematics airhockey::observation
  PRIVATE_LIBS airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(puck_filter_test SOURCES test/puck_filter_test.cpp
    LIBS airhockey::estimator airhockey::physics airhockey::config LABELS unit TIMEOUT 120)
  airhockey_add_test(world_state_test SOURCES test/world_state_test.cpp
    LIBS airhockey::estimator airhockey::physics airhockey::config LABELS unit TIMEOUT 60)
  target_compile_definitions(world_state_test PRIVATE AIRHOCKEY_REPO_ROOT="${PROJECT_SOURCE_DIR}")
endif()
