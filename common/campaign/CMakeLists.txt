# The campaign coordinator's logic (no DDS): campaign file, plan, state on disk, episode records,
# and the episode protocol's state machine (campaign::Coordinator).
find_package(yaml-cpp REQUIRED)
airhockey_add_library(campaign
  SOURCES src/campaign.cpp src/coordinator.cpp
  PUBLIC_LIBS airhockey::hitting_task airhockey::config
  PRIVATE_LIBS airhockey::airhockey_constraints airhockey::runtime yaml-cpp)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(campaign_test SOURCES test/campaign_test.cpp test/coordinator_test.cpp
    LIBS airhockey::campaign LABELS unit TIMEOUT 120)
  target_compile_definitions(campaign_test PRIVATE AIRHOCKEY_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
