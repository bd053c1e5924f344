# airhockey-vision: camera frames (DDS or cv::VideoCapture) -> puck detections.
# airhockey-vision-calibrate: the calibration files it loads.
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc videoio imgcodecs)

add_executable(airhockey-vision src/vision_main.cpp)
target_link_libraries(airhockey-vision PRIVATE airhockey::vision airhockey::dds opencv_imgproc opencv_videoio
  airhockey_warnings)

add_executable(airhockey-vision-calibrate src/calibrate_main.cpp)
target_link_libraries(airhockey-vision-calibrate PRIVATE airhockey::vision airhockey::camera_model airhockey::config
  opencv_imgcodecs airhockey_warnings)
