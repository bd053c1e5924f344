#pragma once
// A sample's CDR bytes, as a Fast DDS writer puts them on the wire (encapsulation header, then
// the CDR of the type fastddsgen generated from idl/), and back: the payload format of a
// recording (recording/recording.hpp).
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "dds/message_types.hpp"

namespace airhockey::status {

template <typename Msg>
std::vector<std::uint8_t> to_cdr(const Msg& m) {
  // One type support per type and thread (constructing one registers the type's TypeObject).
  static thread_local typename dds::MessageTraits<Msg>::PubSubType type;
  Msg& msg = const_cast<Msg&>(m);  // the generated serializer takes void* but does not write
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&msg)());
  if (!type.serialize(&msg, &payload))
    throw std::runtime_error(std::string("cannot serialize a ") + dds::MessageTraits<Msg>::type_name);
  return {payload.data, payload.data + payload.length};
}

/// False if the bytes are not a valid CDR sample of Msg.
template <typename Msg>
bool from_cdr(const std::vector<std::uint8_t>& bytes, Msg& out) {
  static thread_local typename dds::MessageTraits<Msg>::PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size()));
  if (!bytes.empty()) std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<std::uint32_t>(bytes.size());
  try {
    return type.deserialize(&payload, &out);
  } catch (...) {
    return false;  // Fast CDR throws on a truncated buffer
  }
}

}  // namespace airhockey::status
