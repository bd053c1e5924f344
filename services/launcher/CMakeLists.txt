# airhockey-launch: starts and supervises a manifest; airhockey: the umbrella command.
add_executable(airhockey-launch src/launch_main.cpp)
target_link_libraries(airhockey-launch PRIVATE airhockey::launcher airhockey::runtime airhockey_warnings)

add_executable(airhockey src/airhockey_main.cpp)
target_link_libraries(airhockey PRIVATE airhockey::launcher airhockey_warnings)
