find_package(SQLite3 REQUIRED)
airhockey_add_library(recording
  SOURCES src/recording.cpp
  PRIVATE_LIBS SQLite::SQLite3)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(recording_test SOURCES test/recording_test.cpp
    LIBS airhockey::recording SQLite::SQLite3 LABELS unit)
endif()
