find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc calib3d aruco)

airhockey_add_library(camera_model
  SOURCES src/camera_model.cpp
  PUBLIC_LIBS opencv_core
  PRIVATE_LIBS opencv_imgproc opencv_calib3d opencv_aruco airhockey::config)
target_include_directories(airhockey_camera_model SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(camera_model_test SOURCES test/camera_model_test.cpp
    LIBS airhockey::camera_model airhockey::config opencv_imgproc opencv_aruco opencv_imgcodecs
    LABELS unit TIMEOUT 60)
endif()
