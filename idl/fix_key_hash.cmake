# Run after fastddsgen (idl/CMakeLists.txt): makes the instance key hash of keyed types
# deterministic. fastddsgen 2.3's getKey() serializes the key into a buffer held by the type
# support object (m_keyBuffer) and hashes it with an MD5 object held there too (m_md5):
#  - the CDR padding between key members (Heartbeat: the string `service`, then the 4-aligned
#    `pid`) is skipped, not written, so it keeps the bytes of whatever key was serialized there
#    before: the same key hashed to a different instance handle depending on which key the
#    process had hashed last;
#  - one type support object serves every reader and writer of the type in a process, so two
#    threads hashing at once (a reader's receive thread and the heartbeat thread) race on both.
# A reader then saw one service as several instances: Fast DDS 2.9's reader keeps every instance it
# has seen (max_instances), and once the table was full it refused the heartbeats of services it
# already knew under another handle ("History has reached the maximum number of instances"): the
# multi-host status case's LOST services (docs/deployment.md, 2026-12-22).
# After this script, getKey() serializes into a zeroed buffer of the calling thread's own and hashes
# with an MD5 of its own: the key hash of RTPS (the key's CDR, zero-padded), the same in every
# process and on every vendor.
# Inputs: GEN_DIR (the folder of the generated .cxx files), IDL_FILES (names, ';'-separated).
set(marker "idl/fix_key_hash.cmake")
foreach(idl IN LISTS IDL_FILES)
  set(file ${GEN_DIR}/${idl}PubSubTypes.cxx)
  file(READ ${file} text)
  string(FIND "${text}" "${marker}" done)
  if(NOT done EQUAL -1)
    continue()
  endif()
  string(REGEX MATCHALL "::getKey\\(" functions "${text}")
  list(LENGTH functions expected)

  set(fixed "${text}")
  string(REPLACE "#include <fastcdr/Cdr.h>\n" "#include <fastcdr/Cdr.h>\n\n#include <algorithm>\n#include <vector>\n"
         fixed "${fixed}")
  string(REGEX REPLACE
         "eprosima::fastcdr::FastBuffer fastbuffer\\(reinterpret_cast<char\\*>\\(m_keyBuffer\\),\n( +)([A-Za-z0-9_:]+)::getKeyMaxCdrSerializedSize\\(\\)\\);"
         "// ${marker}: a zeroed key buffer and an MD5 of this thread's own.\n            thread_local std::vector<unsigned char> key_buffer;\n            key_buffer.assign(std::max<size_t>(\\2::getKeyMaxCdrSerializedSize(), 16), 0);\n            MD5 md5;\n            eprosima::fastcdr::FastBuffer fastbuffer(reinterpret_cast<char*>(key_buffer.data()),\n\\1\\2::getKeyMaxCdrSerializedSize());"
         fixed "${fixed}")
  string(REPLACE "m_md5.update(m_keyBuffer, " "md5.update(key_buffer.data(), " fixed "${fixed}")
  string(REPLACE "m_md5." "md5." fixed "${fixed}")
  string(REPLACE "handle->value[i] = m_keyBuffer[i];" "handle->value[i] = key_buffer[i];" fixed "${fixed}")

  # Every getKey() rewritten, nothing of the shared buffer or MD5 left in them.
  string(REGEX MATCHALL "// ${marker}: a zeroed key buffer" rewritten "${fixed}")
  list(LENGTH rewritten count)
  string(FIND "${fixed}" "m_md5." md5_left)
  string(REGEX MATCH "<char\\*>\\(m_keyBuffer\\)|m_keyBuffer\\[i\\]|update\\(m_keyBuffer" buffer_left "${fixed}")
  if(NOT count EQUAL expected OR NOT md5_left EQUAL -1 OR buffer_left OR NOT fixed MATCHES "#include <vector>")
    message(FATAL_ERROR "${file}: ${count} of ${expected} getKey() functions rewritten (fastddsgen changed?): "
                        "the generated getKey() must not hash in the shared m_keyBuffer/m_md5")
  endif()
  file(WRITE ${file} "${fixed}")
endforeach()
