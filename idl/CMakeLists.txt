# The IDL contract, compiled at build time by fastddsgen into one library: airhockey::msgs.
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(AIRHOCKEY_IDL_FILES common robot vision learning safety reset ops)
# Other vendors' generators compile the same files (tests/interop: Cyclone DDS's idlc).
set(AIRHOCKEY_IDL_FILES ${AIRHOCKEY_IDL_FILES} PARENT_SCOPE)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(gen_include_dir ${gen_dir})
set(idl_paths)
set(gen_sources)
set(gen_headers)
foreach(idl IN LISTS AIRHOCKEY_IDL_FILES)
  list(APPEND idl_paths ${CMAKE_CURRENT_SOURCE_DIR}/${idl}.idl)
  foreach(suffix "" PubSubTypes TypeObject)
    list(APPEND gen_sources ${gen_dir}/airhockey_msgs/${idl}${suffix}.cxx)
    list(APPEND gen_headers ${gen_dir}/airhockey_msgs/${idl}${suffix}.h)
  endforeach()
endforeach()

# fastddsgen needs an existing output folder and -replace to overwrite. Every IDL file may include
# common.idl, so all outputs depend on all inputs.
add_custom_command(
  OUTPUT ${gen_sources} ${gen_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}/airhockey_msgs
  COMMAND ${FASTDDSGEN} -typeobject -replace -I ${CMAKE_CURRENT_SOURCE_DIR}
          -d ${gen_dir}/airhockey_msgs ${idl_paths}
  # No type-object registration in message constructors, and a deterministic key hash (each script
  # says why).
  COMMAND ${CMAKE_COMMAND} -DGEN_DIR=${gen_dir}/airhockey_msgs "-DIDL_FILES=${AIRHOCKEY_IDL_FILES}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/strip_type_registration.cmake
  COMMAND ${CMAKE_COMMAND} -DGEN_DIR=${gen_dir}/airhockey_msgs "-DIDL_FILES=${AIRHOCKEY_IDL_FILES}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/fix_key_hash.cmake
  DEPENDS ${idl_paths} ${CMAKE_CURRENT_SOURCE_DIR}/strip_type_registration.cmake
          ${CMAKE_CURRENT_SOURCE_DIR}/fix_key_hash.cmake
  COMMENT "fastddsgen: generating the airhockey message types"
  VERBATIM)

add_library(airhockey_msgs ${gen_sources})
add_library(airhockey::msgs ALIAS airhockey_msgs)
# Generated code is not ours to fix: its headers are SYSTEM for consumers, and it is built
# without the project's warning flags.
target_include_directories(airhockey_msgs SYSTEM PUBLIC $<BUILD_INTERFACE:${gen_include_dir}>
  $<BUILD_INTERFACE:${gen_dir}/airhockey_msgs>)
target_link_libraries(airhockey_msgs PUBLIC fastrtps fastcdr)
target_compile_options(airhockey_msgs PRIVATE -w)
set_target_properties(airhockey_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)
