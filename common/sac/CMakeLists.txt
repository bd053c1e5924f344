# SAC learner (LibTorch), replay buffer with its on-disk format, checkpoints, policy export.
find_package(Torch REQUIRED)

airhockey_add_library(sac
  SOURCES
    src/config.cpp
    src/crc32.cpp
    src/replay_buffer.cpp
    src/nets.cpp
    src/fused_step.cpp
    src/agent.cpp
    src/policy.cpp
  PUBLIC_LIBS airhockey::config
  PRIVATE_LIBS airhockey::runtime ${TORCH_LIBRARIES})
# The fused step's loops (sqrt in Adam) vectorise only without errno semantics.
set_source_files_properties(src/fused_step.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
# Torch headers are only used in .cpp files; SYSTEM keeps their warnings out of ours.
target_include_directories(airhockey_sac SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_include_directories(airhockey_sac PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

if(AIRHOCKEY_BUILD_TESTS)
  # Unit tests of the maths, config, replay buffer (with a killed writer) and checkpoints.
  airhockey_add_test(sac_test
    SOURCES test/math_test.cpp test/config_test.cpp test/replay_buffer_test.cpp
            test/agent_test.cpp
    LIBS airhockey::sac ${TORCH_LIBRARIES}
    LABELS unit TIMEOUT 300)
  target_include_directories(sac_test SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  target_include_directories(sac_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_compile_definitions(sac_test PRIVATE AIRHOCKEY_SOURCE_DIR_FALLBACK="${CMAKE_SOURCE_DIR}")
  # Learning test: SAC swings up a pendulum written here.
  airhockey_add_test(sac_learning_test
    SOURCES test/learning_test.cpp test/pendulum.cpp
    LIBS airhockey::sac
    LABELS unit TIMEOUT 120)
  target_include_directories(sac_learning_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/test)
endif()
