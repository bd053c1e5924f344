airhockey_add_library(health
  SOURCES src/monitor.cpp
  PUBLIC_LIBS airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(health_monitor_test SOURCES test/monitor_test.cpp
    LIBS airhockey::health LABELS unit)
endif()
