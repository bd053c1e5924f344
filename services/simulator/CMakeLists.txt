# airhockey-simulator: the DDS shell around physics::Simulation. The loop (clock modes, command
# checks, publication schedule) is a DDS-free library of its own, unit-tested without DDS.
add_library(airhockey_simulator_core STATIC
  src/sim_service_config.cpp src/sim_events.cpp src/sim_runner.cpp)
target_include_directories(airhockey_simulator_core PUBLIC src)
target_link_libraries(airhockey_simulator_core PUBLIC airhockey::physics airhockey::config airhockey::runtime airhockey::health
  PRIVATE airhockey_warnings)

add_executable(airhockey-simulator src/simulator_main.cpp src/sim_messages.cpp)
target_link_libraries(airhockey-simulator PRIVATE airhockey_simulator_core airhockey::dds airhockey_warnings)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(simulator_runner_test SOURCES test/sim_runner_test.cpp src/sim_messages.cpp
    LIBS airhockey_simulator_core airhockey::dds LABELS unit TIMEOUT 120)
endif()
