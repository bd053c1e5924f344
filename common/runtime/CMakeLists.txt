find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

airhockey_add_library(runtime
  SOURCES src/time.cpp src/shutdown.cpp src/service_options.cpp src/logging.cpp src/realtime.cpp src/durable_file.cpp
  PUBLIC_LIBS spdlog::spdlog CLI11::CLI11 Threads::Threads
  PRIVATE_LIBS airhockey::config)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(runtime_test SOURCES test/runtime_test.cpp LIBS airhockey::runtime LABELS unit)
endif()
