# The PA10 reset sequencer's state machine and the table's drift map (Eigen; no DDS).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

airhockey_add_library(reset_sequencer
  SOURCES src/reset_sequencer.cpp src/drift_map.cpp
  PRIVATE_LIBS airhockey::config Eigen3::Eigen)
get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(airhockey_reset_sequencer SYSTEM PRIVATE ${_eigen_inc})

if(AIRHOCKEY_BUILD_TESTS)
  # The emulated PA10 (common/pa10) is the plant of the tests; the library does not depend on it.
  airhockey_add_test(reset_sequencer_test SOURCES test/reset_sequencer_test.cpp
    LIBS airhockey::reset_sequencer airhockey::pa10 airhockey::config LABELS unit TIMEOUT 120)
endif()
