# ATACOM benchmark and the paper's low-dimensional experiments.
if(TARGET airhockey_atacom AND TARGET airhockey_airhockey_constraints)
  add_executable(atacom_bench ${CMAKE_SOURCE_DIR}/bench/atacom/atacom_bench.cpp)
  target_link_libraries(atacom_bench PRIVATE airhockey::airhockey_constraints benchmark::benchmark
    airhockey_warnings)

  find_package(CLI11 QUIET)
  foreach(exp atacom_static2d atacom_dynamic2d)
    add_executable(${exp} ${CMAKE_SOURCE_DIR}/bench/atacom/${exp}.cpp)
    target_link_libraries(${exp} PRIVATE airhockey::atacom airhockey::config airhockey_warnings)
    if(TARGET CLI11::CLI11)
      target_link_libraries(${exp} PRIVATE CLI11::CLI11)
    endif()
  endforeach()
endif()
