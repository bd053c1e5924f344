airhockey_add_library(dds
  SOURCES src/participant.cpp src/validation.cpp src/heartbeat.cpp src/service.cpp src/access.cpp
    src/stream_watch.cpp
  PUBLIC_LIBS airhockey::msgs airhockey::runtime airhockey::config airhockey::health)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(dds_serialization_test SOURCES test/serialization_test.cpp
    LIBS airhockey::dds LABELS unit)
  airhockey_add_test(dds_validation_test SOURCES test/validation_test.cpp
    LIBS airhockey::dds LABELS unit)
  airhockey_add_test(dds_topic_table_test SOURCES test/topic_table_test.cpp
    LIBS airhockey::dds airhockey::runtime LABELS unit)
  # The DDS Security access table against the topic table; the documents made from it.
  airhockey_add_test(dds_access_test SOURCES test/access_test.cpp
    LIBS airhockey::dds airhockey::runtime LABELS unit)
endif()
