# Puck detection and camera calibration (OpenCV; no DDS).
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc calib3d aruco)

airhockey_add_library(vision
  SOURCES src/calibration.cpp src/detector.cpp src/diagnostics.cpp src/simulated_camera.cpp
  PUBLIC_LIBS opencv_core airhockey::camera_model
  PRIVATE_LIBS opencv_imgproc opencv_calib3d opencv_aruco airhockey::config)
target_include_directories(airhockey_vision SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(vision_detection_test SOURCES test/detection_test.cpp
    LIBS airhockey::vision airhockey::camera_model airhockey::config LABELS unit TIMEOUT 120)
  airhockey_add_test(vision_calibration_test SOURCES test/calibration_test.cpp
    LIBS airhockey::vision airhockey::camera_model airhockey::config opencv_imgproc opencv_calib3d opencv_aruco
    LABELS unit TIMEOUT 120)
  airhockey_add_test(vision_diagnostics_test SOURCES test/diagnostics_test.cpp
    LIBS airhockey::vision LABELS unit TIMEOUT 60)
endif()
if(AIRHOCKEY_BUILD_TESTS)
  # The tests read configs/sim/camera.yaml from the source tree.
  foreach(t vision_detection_test vision_calibration_test)
    target_compile_definitions(${t} PRIVATE AIRHOCKEY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endforeach()
endif()
