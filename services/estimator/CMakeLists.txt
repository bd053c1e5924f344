# airhockey-estimator: puck detections + joint states -> puck state and world state.
add_executable(airhockey-estimator src/estimator_main.cpp)
target_link_libraries(airhockey-estimator PRIVATE airhockey::estimator airhockey::dds airhockey_warnings)
