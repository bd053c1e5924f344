# airhockey-reset: the PA10 reset sequencer between episodes.
add_executable(airhockey-reset src/reset_main.cpp)
target_link_libraries(airhockey-reset PRIVATE airhockey::reset_sequencer airhockey::dds airhockey_warnings)
