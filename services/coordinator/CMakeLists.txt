# airhockey-coordinator: the campaign coordinator over DDS (common/campaign), and
# airhockey-campaign (`airhockey campaign run | report | status`).
add_executable(airhockey-coordinator src/coordinator_main.cpp)
target_link_libraries(airhockey-coordinator PRIVATE airhockey::campaign airhockey::campaign_report airhockey::dds
  airhockey::runtime airhockey_warnings)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
add_executable(airhockey-campaign src/campaign_main.cpp)
target_link_libraries(airhockey-campaign PRIVATE airhockey::campaign airhockey::campaign_report airhockey::launcher
  airhockey::runtime yaml-cpp CLI11::CLI11 airhockey_warnings)
add_executable(airhockey-operator src/operator_main.cpp)
target_link_libraries(airhockey-operator PRIVATE airhockey::dds airhockey::runtime airhockey_warnings)
