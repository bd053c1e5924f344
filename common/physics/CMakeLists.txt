# MuJoCo 2.2 (libmujoco-dev). Its CMake package names a missing qhull include folder, so the
# library and header are found directly.
find_library(AIRHOCKEY_MUJOCO_LIBRARY NAMES mujoco REQUIRED)
find_path(AIRHOCKEY_MUJOCO_INCLUDE_DIR NAMES mujoco/mujoco.h REQUIRED)
if(NOT TARGET airhockey_mujoco)
  add_library(airhockey_mujoco INTERFACE)
  target_link_libraries(airhockey_mujoco INTERFACE ${AIRHOCKEY_MUJOCO_LIBRARY})
  target_include_directories(airhockey_mujoco SYSTEM INTERFACE ${AIRHOCKEY_MUJOCO_INCLUDE_DIR})
endif()
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

airhockey_add_library(physics
  SOURCES src/profile.cpp src/physics_core.cpp src/simulation.cpp
  PUBLIC_LIBS airhockey::robot_driver airhockey::camera_model airhockey::pa10 airhockey::iiwa_kinematics
  PRIVATE_LIBS airhockey_mujoco Eigen3::Eigen airhockey::config airhockey::airhockey_constraints)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(physics_test SOURCES test/physics_test.cpp
    LIBS airhockey::physics airhockey::config airhockey::iiwa_kinematics airhockey_mujoco Eigen3::Eigen
    LABELS unit TIMEOUT 120)
  airhockey_add_test(simulation_test SOURCES test/simulation_test.cpp
    LIBS airhockey::physics airhockey::config LABELS unit TIMEOUT 120)
endif()
