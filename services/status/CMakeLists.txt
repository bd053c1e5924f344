# The health monitor service and the operator's status command.
add_executable(airhockey-health src/health_main.cpp)
target_link_libraries(airhockey-health PRIVATE airhockey::dds airhockey::health airhockey_warnings)

add_executable(airhockey-status src/status_main.cpp)
target_link_libraries(airhockey-status PRIVATE airhockey::dds airhockey::health airhockey_warnings)

# The camera pipeline's latency probe (health/pipeline_latency.hpp).
add_executable(airhockey-latency src/latency_main.cpp)
target_link_libraries(airhockey-latency PRIVATE airhockey::dds airhockey::health airhockey_warnings)

# Topic tools (issue 16): `airhockey hz TOPIC`, `airhockey topics`.
add_executable(airhockey-hz src/hz_main.cpp)
target_link_libraries(airhockey-hz PRIVATE airhockey::dds airhockey::health airhockey_warnings)
add_executable(airhockey-topics src/topics_main.cpp)
target_link_libraries(airhockey-topics PRIVATE airhockey::dds airhockey::health airhockey_warnings)
