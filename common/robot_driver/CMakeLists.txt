airhockey_add_library(robot_driver
  SOURCES src/cubic.cpp src/robot_driver.cpp
  PRIVATE_LIBS airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  # Interpolation, limits and safe stop against a model-free plant (no MuJoCo).
  airhockey_add_test(robot_driver_test SOURCES test/robot_driver_test.cpp
    LIBS airhockey::robot_driver airhockey::config LABELS unit TIMEOUT 60)
endif()
