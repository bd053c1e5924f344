airhockey_add_library(launcher
  SOURCES src/manifest.cpp src/process.cpp src/supervisor.cpp src/shm_cleanup.cpp
  PUBLIC_LIBS airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(launcher_test SOURCES test/launcher_test.cpp
    LIBS airhockey::launcher LABELS unit)
endif()
