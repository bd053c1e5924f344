find_package(prometheus-cpp CONFIG REQUIRED)
airhockey_add_library(health
  SOURCES src/monitor.cpp src/pipeline_latency.cpp src/topic_rate.cpp src/topic_graph.cpp src/metrics.cpp
    src/stream_watchdog.cpp
  PUBLIC_LIBS airhockey::config prometheus-cpp::core)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(health_monitor_test SOURCES test/monitor_test.cpp
    LIBS airhockey::health LABELS unit)
  airhockey_add_test(pipeline_latency_test SOURCES test/pipeline_latency_test.cpp
    LIBS airhockey::health LABELS unit)
  airhockey_add_test(topic_rate_test SOURCES test/topic_rate_test.cpp
    LIBS airhockey::health LABELS unit)
  airhockey_add_test(topic_graph_test SOURCES test/topic_graph_test.cpp
    LIBS airhockey::health LABELS unit)
  airhockey_add_test(health_metrics_test SOURCES test/metrics_test.cpp
    LIBS airhockey::health LABELS unit)
  airhockey_add_test(stream_watchdog_test SOURCES test/stream_watchdog_test.cpp
    LIBS airhockey::health LABELS unit)
endif()
