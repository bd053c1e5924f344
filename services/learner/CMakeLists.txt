# airhockey-learner: the episodic SAC learner over DDS (common/learner).
add_executable(airhockey-learner src/learner_main.cpp)
target_link_libraries(airhockey-learner PRIVATE airhockey::learner airhockey::dds airhockey::runtime airhockey_warnings)
