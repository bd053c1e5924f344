cmake_minimum_required(VERSION 3.22)
project(airhockey VERSION 0.1.0 LANGUAGES C CXX)

# Safe online fine-tuning of an air hockey robot: services over DDS, libraries in common/.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AIRHOCKEY_WERROR "Treat compiler warnings as errors" OFF)
option(AIRHOCKEY_BUILD_TESTS "Build the tests" ON)
option(AIRHOCKEY_BUILD_BENCH "Build the benchmarks" ON)
# Sanitizers for every project target, e.g. "address,undefined" (deploy/sanitize.sh) or "thread".
set(AIRHOCKEY_SANITIZE "" CACHE STRING "Compiler sanitizers for every target (-fsanitize=<value>), empty: none")
if(AIRHOCKEY_SANITIZE)
  # GCC 12 reports -Wmaybe-uninitialized inside libstdc++ (std::regex, std::function) under the
  # sanitizers' instrumentation, false positives that -Werror would turn into errors.
  add_compile_options(-fsanitize=${AIRHOCKEY_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all
                      -Wno-maybe-uninitialized)
  add_link_options(-fsanitize=${AIRHOCKEY_SANITIZE})
endif()

# Compile through ccache when it is installed (deploy/install-deps.sh), with paths under the source
# folder hashed relative to it: a rebuild, or another clone on the same machine, takes unchanged
# files from the cache. Before any target, which takes the launcher when it is created.
option(AIRHOCKEY_CCACHE "Compile through ccache when it is installed" ON)
if(AIRHOCKEY_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(AIRHOCKEY_CCACHE_PROGRAM ccache)
  if(AIRHOCKEY_CCACHE_PROGRAM)
    set(CMAKE_C_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} ${AIRHOCKEY_CCACHE_PROGRAM})
    set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} ${AIRHOCKEY_CCACHE_PROGRAM})
  endif()
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(AirhockeyHelpers)

# Every executable lands in build/bin so the launcher finds services by name.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(AIRHOCKEY_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

# The IDL contract: one generated library, airhockey::msgs.
add_subdirectory(idl)

# common/: libraries that know nothing of DDS (except common/dds, the DDS layer itself).
set(AIRHOCKEY_COMPONENTS
  config      # YAML into typed config structs, with validation
  runtime     # time, logging, signals, command line
  dds         # participants from XML profiles, typed writers and readers, heartbeat
  health      # the health monitor's logic (service table, topic rates)
  launcher    # manifest, process supervision
  iiwa_kinematics        # forward kinematics and Jacobians of the iiwa 14 with its mallet
  atacom                 # the ATACOM safety controller (general, Eigen)
  airhockey_constraints  # the 21 constraints of the air hockey task
  observation            # the learner's 33-number observation and the action filter
  physics                # MuJoCo model of robot, table, puck; in-process environment core
  robot_driver           # 50 Hz velocity command -> 1 kHz interpolation + PD torque
  camera_model           # emulated pinhole camera rendering frames with OpenCV
  pa10                   # emulated PA10 reset arm
  reset_sequencer        # the PA10 reset sequencer's state machine
  sac                    # SAC learner (LibTorch), replay buffer, checkpoints
  vision                 # puck detection and camera calibration (OpenCV)
  estimator              # puck Kalman filter and world-state assembly
  safety                 # the safety service's logic: guards, modes, ATACOM in the loop
  hitting_task           # the air hockey hitting task environment and in-process pre-training
  learner                # the episodic SAC learner of a campaign (replay ledger, update batches)
  campaign               # the campaign coordinator's logic: plan, state on disk, episode records
  campaign_report        # the campaign report: learning curve, success by region, constraints
  recording              # recordings of DDS topics in SQLite (airhockey record / replay)
)
foreach(component IN LISTS AIRHOCKEY_COMPONENTS)
  add_subdirectory(common/${component})
endforeach()

# services/: thin DDS shells, one process each.
set(AIRHOCKEY_SERVICES
  status      # health monitor and `airhockey status`
  launcher    # airhockey-launch: starts and supervises a manifest
  simulator   # MuJoCo stand-in for the hardware
  vision      # camera frames -> puck detections
  estimator   # detections + joint states -> world state
  safety      # actions -> safe joint velocity commands (ATACOM), and the test agent
  reset       # the PA10 reset sequencer
  learner     # the episodic SAC learner
  coordinator # the campaign coordinator, and `airhockey campaign`
  security    # `airhockey security`: the DDS Security documents from the access table
)
foreach(service IN LISTS AIRHOCKEY_SERVICES)
  add_subdirectory(services/${service})
endforeach()

if(AIRHOCKEY_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(AIRHOCKEY_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  # Benchmarks and experiment programs, one file per component: bench/<name>.cmake.
  foreach(bench IN ITEMS atacom sac safety sim vision learner reset)
    include(bench/${bench}.cmake)
  endforeach()
endif()

# Install rules and the Debian package: cmake/Packaging.cmake (cd build && cpack).
include(Packaging)
