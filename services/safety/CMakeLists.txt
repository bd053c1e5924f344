# airhockey-safety (ATACOM between the learner and the robot driver) and airhockey-test-agent.
add_executable(airhockey-safety src/safety_main.cpp)
target_link_libraries(airhockey-safety PRIVATE airhockey::dds airhockey::safety airhockey_warnings)

add_executable(airhockey-test-agent src/test_agent_main.cpp)
target_link_libraries(airhockey-test-agent PRIVATE airhockey::dds airhockey_warnings)
