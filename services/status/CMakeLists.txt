# The health monitor service and the operator's status command.
add_executable(airhockey-health src/health_main.cpp)
target_link_libraries(airhockey-health PRIVATE airhockey::dds airhockey::health airhockey_warnings)

add_executable(airhockey-status src/status_main.cpp)
target_link_libraries(airhockey-status PRIVATE airhockey::dds airhockey::health airhockey_warnings)
