find_package(Eigen3 3.4 REQUIRED NO_MODULE)

airhockey_add_library(iiwa_kinematics
  SOURCES src/iiwa_kinematics.cpp
  PUBLIC_LIBS Eigen3::Eigen)
# Eigen's headers are third-party: keep their warnings out of ours.
get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(airhockey_iiwa_kinematics SYSTEM PUBLIC ${_eigen_inc})

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(iiwa_kinematics_test SOURCES test/iiwa_kinematics_test.cpp
    LIBS airhockey::iiwa_kinematics LABELS unit TIMEOUT 60)
endif()
