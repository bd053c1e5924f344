# The PA10 reset sequencer's state machine (no DDS).
airhockey_add_library(reset_sequencer
  SOURCES src/reset_sequencer.cpp
  PRIVATE_LIBS airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  # The emulated PA10 (common/pa10) is the plant of the tests; the library does not depend on it.
  airhockey_add_test(reset_sequencer_test SOURCES test/reset_sequencer_test.cpp
    LIBS airhockey::reset_sequencer airhockey::pa10 airhockey::config LABELS unit TIMEOUT 120)
endif()
