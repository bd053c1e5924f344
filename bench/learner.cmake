# The learner service's costs on its own code path: act latency and the update batch after a
# 500-step episode. Run: build/bin/learner_bench
if(TARGET airhockey::learner)
  find_package(CLI11 REQUIRED)
  add_executable(learner_bench ${CMAKE_CURRENT_LIST_DIR}/learner/learner_bench.cpp)
  target_link_libraries(learner_bench PRIVATE airhockey::learner CLI11::CLI11 airhockey_warnings)
  target_compile_definitions(learner_bench PRIVATE AIRHOCKEY_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()

# The campaign's fine-tuning scheme in process (EpisodicLearner + HittingEnv), for fast studies of
# the learning settings. Run: build/bin/finetune_probe --help
if(TARGET airhockey::learner)
  add_executable(finetune_probe ${CMAKE_CURRENT_LIST_DIR}/learner/finetune_probe.cpp)
  target_link_libraries(finetune_probe PRIVATE airhockey::learner airhockey::campaign CLI11::CLI11 airhockey_warnings)
  target_compile_definitions(finetune_probe PRIVATE AIRHOCKEY_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()

# finetune_probe as a program: a seed reproduces a run; --run-dir writes the campaign's
# evaluations.csv (about 15 s).
if(TARGET finetune_probe AND TARGET airhockey_test_support)
  airhockey_add_test(finetune_probe_test SOURCES ${CMAKE_CURRENT_LIST_DIR}/learner/finetune_probe_test.cpp
    LIBS airhockey_test_support airhockey::campaign_report LABELS "unit" TIMEOUT 300)
  add_dependencies(finetune_probe_test finetune_probe)
endif()

# What the learner stored: replay files of campaigns and finetune_probe side by side.
# Run: build/bin/replay_inspect RUN/learner/replay.bin ...
if(TARGET airhockey::learner)
  add_executable(replay_inspect ${CMAKE_CURRENT_LIST_DIR}/learner/replay_inspect.cpp)
  target_link_libraries(replay_inspect PRIVATE airhockey::learner airhockey_warnings)
  target_compile_definitions(replay_inspect PRIVATE AIRHOCKEY_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
