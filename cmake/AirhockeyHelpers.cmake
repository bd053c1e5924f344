# Shared build settings for every target of the project.

# Warnings, as an interface target that every project target links PRIVATE.
add_library(airhockey_warnings INTERFACE)
target_compile_options(airhockey_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Wunused -Woverloaded-virtual -Wformat=2
  $<$<BOOL:${AIRHOCKEY_WERROR}>:-Werror>)

# airhockey_add_library(<name> SOURCES ... PUBLIC_LIBS ... PRIVATE_LIBS ...)
# A component library airhockey_<name> with alias airhockey::<name>, headers under
# include/<name>/ in the component folder.
function(airhockey_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  add_library(airhockey_${name} ${ARG_SOURCES})
  add_library(airhockey::${name} ALIAS airhockey_${name})
  target_include_directories(airhockey_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_link_libraries(airhockey_${name} PUBLIC ${ARG_PUBLIC_LIBS}
    PRIVATE airhockey_warnings ${ARG_PRIVATE_LIBS})
  set_target_properties(airhockey_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# airhockey_add_test(<name> SOURCES ... LIBS ... LABELS ... [TIMEOUT s])
# A GoogleTest executable registered with CTest; LABELS from: unit, integration, slow.
function(airhockey_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main airhockey_warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
    ENVIRONMENT "AIRHOCKEY_BIN_DIR=${CMAKE_BINARY_DIR}/bin;AIRHOCKEY_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endfunction()
