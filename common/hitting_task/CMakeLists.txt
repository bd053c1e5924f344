# The air hockey hitting task over the in-process simulation (no DDS; actions through the safety
# library's action path, the code the safety service runs), and the pre-training
# command airhockey-pretrain (LibTorch through airhockey::sac; torch stays out of the headers).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
get_filename_component(AIRHOCKEY_REPO_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)

airhockey_add_library(hitting_task
  SOURCES src/task_config.cpp src/hitting_env.cpp src/scripted_striker.cpp src/estimated_referee.cpp
  PUBLIC_LIBS airhockey::physics airhockey::config airhockey::airhockey_constraints airhockey::observation
    airhockey::iiwa_kinematics airhockey::safety airhockey::estimator
  PRIVATE_LIBS airhockey::atacom Eigen3::Eigen)

# The pre-training loop (library, so the tests can reach its pieces) and the command.
airhockey_add_library(hitting_pretrain
  SOURCES apps/pretrain.cpp
  PUBLIC_LIBS airhockey::hitting_task airhockey::sac
  PRIVATE_LIBS airhockey::runtime)
target_include_directories(airhockey_hitting_pretrain PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/apps)
add_executable(airhockey-pretrain apps/pretrain_main.cpp)
target_link_libraries(airhockey-pretrain PRIVATE airhockey::hitting_pretrain airhockey::runtime airhockey_warnings)

# The scripted striker over the evaluation starts (speed and success through the action path).
find_package(CLI11 REQUIRED)
add_executable(scripted_striker apps/striker_main.cpp)
target_link_libraries(scripted_striker PRIVATE airhockey::hitting_task airhockey::sac CLI11::CLI11 airhockey_warnings)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(hitting_task_test SOURCES test/hitting_task_test.cpp
    LIBS airhockey::hitting_task airhockey::atacom airhockey::iiwa_kinematics airhockey::config Eigen3::Eigen
    LABELS unit TIMEOUT 300)
  airhockey_add_test(pretrain_test SOURCES test/pretrain_test.cpp
    LIBS airhockey::hitting_pretrain
    LABELS integration slow TIMEOUT 600)
  add_dependencies(pretrain_test airhockey-pretrain)
  find_package(yaml-cpp REQUIRED)
  airhockey_add_test(shipped_policy_test SOURCES test/shipped_policy_test.cpp
    LIBS airhockey::hitting_task airhockey::sac yaml-cpp LABELS unit TIMEOUT 300)
  target_compile_definitions(shipped_policy_test PRIVATE AIRHOCKEY_SOURCE_DIR="${AIRHOCKEY_REPO_ROOT}")
endif()
