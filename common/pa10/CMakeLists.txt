airhockey_add_library(pa10
  SOURCES src/pa10.cpp
  PRIVATE_LIBS airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(pa10_test SOURCES test/pa10_test.cpp
    LIBS airhockey::pa10 airhockey::config LABELS unit TIMEOUT 60)
endif()
