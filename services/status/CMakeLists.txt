# The health monitor service and the operator's status command.
find_package(prometheus-cpp CONFIG REQUIRED)  # the health monitor's metrics endpoint (pull: its HTTP server)
add_executable(airhockey-health src/health_main.cpp)
target_link_libraries(airhockey-health PRIVATE airhockey::dds airhockey::health prometheus-cpp::pull airhockey_warnings)

add_executable(airhockey-status src/status_main.cpp)
target_link_libraries(airhockey-status PRIVATE airhockey::dds airhockey::health airhockey_warnings)

# The camera pipeline's latency probe (health/pipeline_latency.hpp).
add_executable(airhockey-latency src/latency_main.cpp)
target_link_libraries(airhockey-latency PRIVATE airhockey::dds airhockey::health airhockey_warnings)

# Topic tools: `airhockey hz TOPIC`, `airhockey topics`.
add_executable(airhockey-hz src/hz_main.cpp)
target_link_libraries(airhockey-hz PRIVATE airhockey::dds airhockey::health airhockey_warnings)
add_executable(airhockey-topics src/topics_main.cpp)
target_link_libraries(airhockey-topics PRIVATE airhockey::dds airhockey::health airhockey_warnings)

# Recording and replay: `airhockey record`, `airhockey replay` (common/recording).
set(idl_sources_cpp ${CMAKE_CURRENT_BINARY_DIR}/idl_sources.cpp)
set(idl_inputs)
list(JOIN AIRHOCKEY_IDL_FILES "," idl_names)
foreach(f IN LISTS AIRHOCKEY_IDL_FILES)
  list(APPEND idl_inputs ${PROJECT_SOURCE_DIR}/idl/${f}.idl)
endforeach()
add_custom_command(OUTPUT ${idl_sources_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUT=${idl_sources_cpp} -DIDL_DIR=${PROJECT_SOURCE_DIR}/idl
          -DFILES=${idl_names} -P ${PROJECT_SOURCE_DIR}/cmake/EmbedIdl.cmake
  DEPENDS ${idl_inputs} ${PROJECT_SOURCE_DIR}/cmake/EmbedIdl.cmake
  COMMENT "Embedding idl/ into airhockey-record")
add_executable(airhockey-record src/record_main.cpp ${idl_sources_cpp})
target_link_libraries(airhockey-record PRIVATE airhockey::dds airhockey::recording airhockey_warnings)
add_executable(airhockey-replay src/replay_main.cpp)
target_link_libraries(airhockey-replay PRIVATE airhockey::dds airhockey::recording airhockey_warnings)
add_executable(airhockey-echo src/echo_main.cpp)
target_link_libraries(airhockey-echo PRIVATE airhockey::dds airhockey_warnings)
