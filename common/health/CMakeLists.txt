airhockey_add_library(health
  SOURCES src/monitor.cpp src/pipeline_latency.cpp
  PUBLIC_LIBS airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(health_monitor_test SOURCES test/monitor_test.cpp
    LIBS airhockey::health LABELS unit)
  airhockey_add_test(pipeline_latency_test SOURCES test/pipeline_latency_test.cpp
    LIBS airhockey::health LABELS unit)
endif()
