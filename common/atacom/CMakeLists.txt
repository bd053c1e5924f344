find_package(Eigen3 3.4 REQUIRED NO_MODULE)

airhockey_add_library(atacom
  SOURCES src/constraint_set.cpp src/system.cpp src/tangent_space.cpp src/controller.cpp
          src/second_order.cpp src/config_io.cpp
  PUBLIC_LIBS Eigen3::Eigen airhockey::config)
# Eigen's headers are third-party: keep their warnings out of ours.
get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(airhockey_atacom SYSTEM PUBLIC ${_eigen_inc})

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(atacom_core_test SOURCES test/core_test.cpp test/examples_test.cpp
    test/smooth_basis_test.cpp test/extensions_test.cpp
    LIBS airhockey::atacom LABELS unit TIMEOUT 120)
endif()
