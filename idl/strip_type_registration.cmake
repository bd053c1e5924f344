# Run after fastddsgen (idl/CMakeLists.txt): removes the type-object registration that fastddsgen
# 2.3 puts in every generated message constructor. That registration builds the complete type
# object again at each construction (its lookup uses the unqualified name and never finds the one
# registered under the qualified name) and writes into Fast DDS's process-wide TypeObjectFactory
# without a lock around the whole: two threads constructing messages at once (a reader created
# while a listener thread copies a sample) crashed airhockey-status and airhockey-vision in
# TypeIdentifier::operator= (docs/interop.md, 2026-12-22). The type objects are registered once,
# before any participant exists, by dds::Participant (common/dds/src/participant.cpp).
# Inputs: GEN_DIR (the folder of the generated .cxx files), IDL_FILES (names, ';'-separated).
foreach(idl IN LISTS IDL_FILES)
  set(file ${GEN_DIR}/${idl}.cxx)
  file(READ ${file} text)
  set(call "    // Just to register all known types\n    register${idl}Types();\n")
  string(REPLACE "${call}" "    // type objects: registered once by dds::Participant (idl/strip_type_registration.cmake)\n"
         stripped "${text}")
  string(FIND "${stripped}" "register${idl}Types();" left)
  if(NOT left EQUAL -1)
    message(FATAL_ERROR "${file}: a register${idl}Types() call is left in a form this script does not know "
                        "(fastddsgen changed?): the generated constructors must not register type objects")
  endif()
  if(NOT stripped STREQUAL text)
    file(WRITE ${file} "${stripped}")
  endif()
endforeach()
