# Another vendor on the wire: a Cyclone DDS program built from our idl/ with Cyclone's
# own generator (idlc, C), and the integration test that runs it against a running service set.
# Cyclone DDS is a test dependency (deploy/install-deps.sh installs cyclonedds-dev and
# cyclonedds-tools). With the option below and without Cyclone the test is still registered, and
# fails, saying why: it never passes by not running.
# The test runs the set as shipped: without XTypes type information in discovery (the default
# since 2026-12-25). Until 2026-12-22 Fast DDS then "sometimes failed to match its own endpoints"
# (3 of 4 runs passed): that was a crash of ours in the generated type-object registration
# (docs/interop.md; idl/strip_type_registration.cmake), so the test is part of the suite now. -DAIRHOCKEY_INTEROP_TEST=OFF leaves it out. The probe is
# always built.
option(AIRHOCKEY_INTEROP_TEST "Register cyclone_interop_test (docs/interop.md)" ON)
find_package(CycloneDDS CONFIG QUIET)
find_program(AIRHOCKEY_IDLC idlc)

set(interop_sets_ok FALSE)
if(TARGET airhockey-simulator AND TARGET airhockey-vision AND TARGET airhockey-estimator AND TARGET airhockey-safety)
  set(interop_sets_ok TRUE)
endif()

if(NOT CycloneDDS_FOUND OR NOT AIRHOCKEY_IDLC)
  if(NOT AIRHOCKEY_INTEROP_TEST)
    return()
  endif()
  message(WARNING "Cyclone DDS (cyclonedds-dev) or its idlc (cyclonedds-tools) not found: "
                  "cyclone_interop_test is registered to FAIL. Run deploy/install-deps.sh.")
  add_test(NAME cyclone_interop_test
           COMMAND sh -c "echo 'Cyclone DDS was not found at configure time: install cyclonedds-dev and cyclonedds-tools (deploy/install-deps.sh) and reconfigure'; exit 1")
  set_tests_properties(cyclone_interop_test PROPERTIES LABELS "integration;interop")
  return()
endif()
message(STATUS "Cyclone DDS ${CycloneDDS_VERSION} found: building airhockey-cyclone-probe and cyclone_interop_test")

# idlc, at build time, on the same IDL files fastddsgen compiles (idl/CMakeLists.txt).
set(cyc_dir ${CMAKE_CURRENT_BINARY_DIR}/cyclone_msgs)
set(cyc_idl)
set(cyc_sources)
foreach(idl IN LISTS AIRHOCKEY_IDL_FILES)
  list(APPEND cyc_idl ${PROJECT_SOURCE_DIR}/idl/${idl}.idl)
  list(APPEND cyc_sources ${cyc_dir}/${idl}.c)
endforeach()
set(cyc_commands)
foreach(idl IN LISTS cyc_idl)
  list(APPEND cyc_commands COMMAND ${AIRHOCKEY_IDLC} -Wno-implicit-extensibility -I ${PROJECT_SOURCE_DIR}/idl -o ${cyc_dir} ${idl})
endforeach()
string(REPLACE ".c" ".h" cyc_headers "${cyc_sources}")
add_custom_command(
  OUTPUT ${cyc_sources} ${cyc_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${cyc_dir}
  ${cyc_commands}
  DEPENDS ${cyc_idl}
  COMMENT "idlc (Cyclone DDS): generating the airhockey message types in C"
  VERBATIM)
add_library(airhockey_cyclone_msgs STATIC ${cyc_sources})
target_include_directories(airhockey_cyclone_msgs SYSTEM PUBLIC ${cyc_dir})
target_link_libraries(airhockey_cyclone_msgs PUBLIC CycloneDDS::ddsc)
target_compile_options(airhockey_cyclone_msgs PRIVATE -w)

add_executable(airhockey-cyclone-probe cyclone_probe_main.cpp)
target_link_libraries(airhockey-cyclone-probe PRIVATE airhockey_cyclone_msgs airhockey_warnings)

if(interop_sets_ok AND AIRHOCKEY_INTEROP_TEST)
  airhockey_add_test(cyclone_interop_test SOURCES ${PROJECT_SOURCE_DIR}/tests/integration/cyclone_interop_test.cpp
    LIBS airhockey_test_support airhockey::dds LABELS "integration;interop" TIMEOUT 300)
  add_dependencies(cyclone_interop_test airhockey-cyclone-probe airhockey-simulator airhockey-vision
    airhockey-estimator airhockey-safety airhockey-health airhockey-launch airhockey)
  # It measures a 1 kHz stream's fraction and checks /dev/shm: nothing else may run beside it.
  set_tests_properties(cyclone_interop_test PROPERTIES RUN_SERIAL TRUE)
elseif(AIRHOCKEY_INTEROP_TEST)
  message(WARNING "cyclone_interop_test needs the simulator, vision, estimator and safety services: not configured")
endif()
