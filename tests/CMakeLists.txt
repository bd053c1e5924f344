# Integration tests: real service processes talking over DDS on this machine.
#
# Each test process takes a DDS domain of its own (tests/support/test_env.hpp: a lock file per
# domain id under /tmp, held for the process's life), so tests running at once cannot cross-talk.
# A test that measures a rate or a wall-clock timing, or checks /dev/shm before and after, is
# RUN_SERIAL: under `ctest -j` nothing else of the suite runs beside it and loads the 2 cores.

# A test peer that publishes / receives the sample messages of any topic.
add_executable(airhockey-dds-peer support/dds_peer_main.cpp)
target_include_directories(airhockey-dds-peer PRIVATE ${PROJECT_SOURCE_DIR}/common/dds/test)
target_link_libraries(airhockey-dds-peer PRIVATE airhockey::dds airhockey_warnings)

add_library(airhockey_test_support INTERFACE)
target_include_directories(airhockey_test_support INTERFACE support)
target_link_libraries(airhockey_test_support INTERFACE airhockey::launcher)

# The harness itself: missing RESULT keys fail, domain reservations exclude each other.
airhockey_add_test(test_env_test SOURCES support/test_env_test.cpp LIBS airhockey_test_support LABELS "unit")
# deploy/test.sh's check that no test skipped outside tests/skip-allowlist.txt.
add_test(NAME check_skips_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/check_skips_test.sh)
set_tests_properties(check_skips_test PROPERTIES LABELS "unit")

airhockey_add_test(dds_exchange_test SOURCES integration/dds_exchange_test.cpp
  LIBS airhockey_test_support airhockey::dds LABELS "integration" TIMEOUT 900)
add_dependencies(dds_exchange_test airhockey-dds-peer)
# It measures a 1 kHz stream's rate: nothing else may run beside it.
set_tests_properties(dds_exchange_test PROPERTIES RUN_SERIAL TRUE)

airhockey_add_test(launch_integration_test SOURCES integration/launch_test.cpp
  LIBS airhockey_test_support LABELS "integration" TIMEOUT 300)
add_dependencies(launch_integration_test airhockey-dds-peer airhockey-launch airhockey-health airhockey-status airhockey)
# It checks /dev/shm before and after, so nothing else may run beside it.
set_tests_properties(launch_integration_test PROPERTIES RUN_SERIAL TRUE)

# The topic tools: `airhockey topics` and `airhockey hz` against airhockey-dds-peer.
airhockey_add_test(topic_tools_test SOURCES integration/topic_tools_test.cpp
  LIBS airhockey_test_support LABELS "integration" TIMEOUT 300)
add_dependencies(topic_tools_test airhockey-dds-peer airhockey airhockey-topics airhockey-hz airhockey-echo airhockey-health)
# It measures a 1 kHz stream's rate and checks /dev/shm: nothing else may run beside it.
set_tests_properties(topic_tools_test PROPERTIES RUN_SERIAL TRUE)

# The simulator service with a DDS client process: real-time rate and frames, scaled clock,
# lock-step exactness, the arm moves as commanded, bad commands counted.
if(TARGET airhockey-simulator)
  add_executable(airhockey-sim-probe support/sim_probe_main.cpp)
  target_link_libraries(airhockey-sim-probe PRIVATE airhockey::dds airhockey_warnings)
  airhockey_add_test(simulator_integration_test SOURCES integration/simulator_test.cpp
    LIBS airhockey_test_support LABELS "integration" TIMEOUT 300)
  add_dependencies(simulator_integration_test airhockey-simulator airhockey-sim-probe airhockey-status)
  # It checks /dev/shm before and after, and measures rates: nothing else may run beside it.
  set_tests_properties(simulator_integration_test PROPERTIES RUN_SERIAL TRUE)
endif()

# Simulator, vision and estimator as separate processes: the world state at the control rate,
# its puck against the ground truth.
if(TARGET airhockey-simulator AND TARGET airhockey-vision AND TARGET airhockey-estimator)
  airhockey_add_test(vision_estimator_integration_test SOURCES integration/vision_estimator_test.cpp
    LIBS airhockey_test_support airhockey::dds airhockey::runtime airhockey::health airhockey::camera_model opencv_videoio
    LABELS "integration" TIMEOUT 300)
  add_dependencies(vision_estimator_integration_test airhockey-simulator airhockey-vision airhockey-estimator)
  # It checks /dev/shm before and after, and measures rates: nothing else may run beside it.
  set_tests_properties(vision_estimator_integration_test PROPERTIES RUN_SERIAL TRUE)
endif()

# The safety service: a client that plays robot, learner and coordinator against a
# real airhockey-safety process, and one test per guard.
if(TARGET airhockey-safety)
  add_executable(airhockey-safety-client support/safety_client_main.cpp)
  target_link_libraries(airhockey-safety-client PRIVATE airhockey::dds airhockey::safety airhockey_warnings)
  airhockey_add_test(safety_guard_test SOURCES integration/safety_guard_test.cpp
    LIBS airhockey_test_support LABELS "integration" TIMEOUT 300)
  add_dependencies(safety_guard_test airhockey-safety airhockey-safety-client)
  # Its guards count actions later than 30 ms and joint states older than their period: timing
  # on the wall clock, so nothing else may run beside it.
  set_tests_properties(safety_guard_test PROPERTIES RUN_SERIAL TRUE)
endif()

# The closed loop through DDS against the simulator: 200 random-action episodes.
if(TARGET airhockey-safety AND TARGET airhockey-simulator)
  airhockey_add_test(safety_closed_loop_test SOURCES integration/safety_closed_loop_test.cpp
    LIBS airhockey_test_support LABELS "integration;slow" TIMEOUT 1800)
  add_dependencies(safety_closed_loop_test airhockey-safety airhockey-safety-client airhockey-test-agent
    airhockey-simulator)
  # Its homing runs the simulator in real time too, with a tolerance set for the DDS loop's
  # timing: nothing else may run beside it.
  set_tests_properties(safety_closed_loop_test PROPERTIES RUN_SERIAL TRUE)
endif()

# The PA10 reset over DDS: simulator, vision, estimator, safety and the reset sequencer
# as processes; a reset to RESET_DONE within tolerance, and the interlock broken on purpose.
if(TARGET airhockey-reset AND TARGET airhockey-simulator AND TARGET airhockey-vision AND TARGET airhockey-estimator
   AND TARGET airhockey-safety)
  airhockey_add_test(reset_integration_test SOURCES integration/reset_test.cpp
    LIBS airhockey_test_support airhockey::dds LABELS "integration;slow" TIMEOUT 1200)
  add_dependencies(reset_integration_test airhockey-reset airhockey-simulator airhockey-vision airhockey-estimator
    airhockey-safety)
endif()

# The fine-tuning campaign over DDS: every service a process under `airhockey campaign
# run`; a small campaign completes with every episode once, and faults (SIGKILL of the learner,
# coordinator, reset sequencer, estimator) lose nothing.
if(TARGET airhockey-campaign AND TARGET airhockey-learner AND TARGET airhockey-coordinator)
  airhockey_add_test(campaign_integration_test SOURCES integration/campaign_test.cpp
    LIBS airhockey_test_support airhockey::dds airhockey::campaign airhockey::sac LABELS "integration;slow" TIMEOUT 1500)
  add_dependencies(campaign_integration_test airhockey-campaign airhockey-learner airhockey-coordinator airhockey-reset
    airhockey-simulator airhockey-vision airhockey-estimator airhockey-safety)
endif()

# The lab across hosts: network namespaces as the robot, vision, learner hosts and an
# operator console, the lab manifest (configs/launch/lab.yaml) with its discovery servers, the
# topics between hosts, `airhockey status` from the console, the safety loop with the learner's
# link down for 2 s, the discovery servers killed and restarted; then the same lab secured (DDS
# Security, no servers: intruders, revocation). Needs root (skips, saying why, without); about
# three and a half minutes.
add_executable(airhockey-multihost-probe support/multihost_probe_main.cpp)
target_link_libraries(airhockey-multihost-probe PRIVATE airhockey::dds airhockey::runtime airhockey_warnings)
# In the default suite (RUN_SERIAL, about 210 s); -DAIRHOCKEY_MULTIHOST_TEST=OFF leaves it out.
# Alone: `ctest -L multihost -V`.
option(AIRHOCKEY_MULTIHOST_TEST "Register the multi-host namespace test" ON)
if(AIRHOCKEY_MULTIHOST_TEST AND TARGET airhockey-simulator AND TARGET airhockey-safety AND TARGET airhockey-vision
   AND TARGET airhockey-estimator AND TARGET airhockey-reset)
  airhockey_add_test(multihost_integration_test SOURCES integration/multihost_test.cpp
    LIBS airhockey_test_support LABELS "integration;multihost;slow" TIMEOUT 600)
  add_dependencies(multihost_integration_test airhockey airhockey-launch airhockey-status airhockey-health
    airhockey-multihost-probe airhockey-safety-client airhockey-test-agent airhockey-simulator airhockey-safety
    airhockey-reset airhockey-vision airhockey-estimator)
  # It measures rates and a guard time, and checks /dev/shm: nothing else may run beside it.
  # Without root its cases skip, saying why, and CTest reports it as skipped, not passed (and
  # deploy/test.sh fails unless tests/skip-allowlist.txt allows it); as root a set-up failure fails.
  set_tests_properties(multihost_integration_test PROPERTIES RUN_SERIAL TRUE
    SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endif()

# Another vendor on the wire: a Cyclone DDS program from our IDL against a running set.
add_subdirectory(interop)

# Recording and replay: record a vision + estimator run, replay its camera frames into
# a fresh pair on another domain; the puck states agree.
if(TARGET airhockey-simulator AND TARGET airhockey-vision AND TARGET airhockey-estimator)
  airhockey_add_test(record_replay_test SOURCES integration/record_replay_test.cpp
    LIBS airhockey_test_support airhockey::dds yaml-cpp LABELS "integration" TIMEOUT 300)
  add_dependencies(record_replay_test airhockey-record airhockey-replay airhockey-simulator airhockey-vision
    airhockey-estimator)
  # A real-time camera stream and a /dev/shm check: nothing else may run beside it.
  set_tests_properties(record_replay_test PROPERTIES RUN_SERIAL TRUE)
endif()

# The health monitor's Prometheus endpoint scraped on a running set.
if(TARGET airhockey-simulator AND TARGET airhockey-safety)
  airhockey_add_test(health_metrics_integration_test SOURCES integration/metrics_test.cpp
    LIBS airhockey_test_support airhockey::dds LABELS "integration" TIMEOUT 300)
  add_dependencies(health_metrics_integration_test airhockey-health airhockey-simulator airhockey-safety)
  # A 1 kHz rate and a /dev/shm check: nothing else may run beside it.
  set_tests_properties(health_metrics_integration_test PROPERTIES RUN_SERIAL TRUE)
endif()

# The service units of deploy/systemd: systemd-analyze verify.
airhockey_add_test(systemd_units_test SOURCES integration/systemd_units_test.cpp
  LIBS airhockey_test_support LABELS "unit" TIMEOUT 120)
add_dependencies(systemd_units_test airhockey)

# DDS Security: the lab's PKI (deploy/security/make-pki.sh, openssl), the secured safety
# loop, and participants without credentials, with the wrong identity, another CA's or an expired
# certificate.
if(TARGET airhockey-simulator AND TARGET airhockey-safety)
  airhockey_add_test(security_integration_test SOURCES integration/security_test.cpp
    LIBS airhockey_test_support LABELS "integration;security" TIMEOUT 600)
  add_dependencies(security_integration_test airhockey-security airhockey-simulator airhockey-safety
    airhockey-safety-client airhockey-dds-peer airhockey-hz)
  # It measures the joint states' rate: nothing else may run beside it.
  set_tests_properties(security_integration_test PROPERTIES RUN_SERIAL TRUE)
endif()

# The Debian package: cpack from this build, its dependencies, contents, and the demo
# set run from the unpacked package alone.
airhockey_add_test(package_test SOURCES integration/package_test.cpp
  LIBS airhockey_test_support LABELS "integration;package;slow" TIMEOUT 900)
add_dependencies(package_test airhockey airhockey-launch airhockey-status airhockey-simulator airhockey-vision
  airhockey-estimator airhockey-health)
# It runs the demo set and checks its status after 12 s: nothing else may run beside it.
set_tests_properties(package_test PROPERTIES RUN_SERIAL TRUE)
