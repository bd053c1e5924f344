# The episodic SAC learner of a campaign (no DDS): acting from world states, transitions with the
# hitting task's reward, the crash-safe replay file and ledger, update batches, checkpoints.
airhockey_add_library(learner
  SOURCES src/episodic_learner.cpp
  PUBLIC_LIBS airhockey::sac airhockey::hitting_task airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(learner_test SOURCES test/episodic_learner_test.cpp
    LIBS airhockey::learner LABELS unit TIMEOUT 300)
  target_compile_definitions(learner_test PRIVATE AIRHOCKEY_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
