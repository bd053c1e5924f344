find_package(yaml-cpp 0.7 REQUIRED)

airhockey_add_library(config
  SOURCES src/config.cpp src/data_root.cpp
  PUBLIC_LIBS yaml-cpp)
# The source tree, the first place data_root() looks after $AIRHOCKEY_SOURCE_DIR.
target_compile_definitions(airhockey_config PRIVATE AIRHOCKEY_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(config_test SOURCES test/config_test.cpp LIBS airhockey::config LABELS unit)
endif()
