find_package(yaml-cpp 0.7 REQUIRED)

airhockey_add_library(config
  SOURCES src/config.cpp
  PUBLIC_LIBS yaml-cpp)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(config_test SOURCES test/config_test.cpp LIBS airhockey::config LABELS unit)
endif()
