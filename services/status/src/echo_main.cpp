// airhockey-echo (also `airhockey echo TOPIC`): prints the samples of one topic, like
// `ros2 topic echo`: YAML documents (default) or JSON lines, all fields or the chosen ones.
//
//   airhockey echo TOPIC [--domain N] [--format yaml|json] [--fields header.stamp_ns,puck.x_m]
//                        [--count N] [--max-array 16]
//
// No per-topic code: the reader is the topic's own (its QoS class, the services' validation),
// and the fields are printed from the type's description that fastddsgen registered with Fast
// DDS (-typeobject): the sample's CDR is read back as DynamicData and walked member by member.
// Arrays and sequences longer than --max-array print their first elements and their length.
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <cstdio>
#include <map>
#include <mutex>
#include <sstream>

#include <fastrtps/types/DynamicData.h>
#include <fastrtps/types/DynamicDataFactory.h>
#include <fastrtps/types/DynamicPubSubType.h>
#include <fastrtps/types/DynamicTypeMember.h>
#include <fastrtps/types/MemberDescriptor.h>
#include <fastrtps/types/TypeDescriptor.h>
#include <fastrtps/types/TypeObjectFactory.h>

#include "cdr.hpp"
#include "dds/service.hpp"

namespace airhockey::status {

namespace ft = eprosima::fastrtps::types;

struct EchoConfig {
  std::optional<int> domain_id;
};
void read_config(config::Node& n, EchoConfig& c) { n.optional("domain_id", c.domain_id, config::Range{0, 232}); }

std::string topic_name;
std::string format = "yaml";
std::string field_list;
std::uint64_t count = 0;
std::size_t max_array = 16;

// A printed value: a scalar (already formatted), an object (named children) or a list.
struct Node {
  enum Kind { kScalar, kObject, kList } kind = kScalar;
  std::string text;        // kScalar: JSON-ready (numbers bare, strings quoted)
  std::vector<std::pair<std::string, Node>> children;  // kObject: by name; kList: names empty
  std::size_t omitted = 0;  // kList: elements left out beyond max_array
};

std::string quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
      continue;
    }
    out += c;
  }
  return out + "\"";
}

std::string number(double v) {
  if (!std::isfinite(v)) return quote(std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf"));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

ft::DynamicType_ptr resolve(ft::DynamicType_ptr t) {
  while (t && t->get_kind() == ft::TK_ALIAS) t = t->get_descriptor()->get_base_type();
  return t;
}

Node walk_struct(ft::DynamicData* data, const ft::DynamicType_ptr& type);

// The value `id` of `data`, of type `type`.
Node walk_value(ft::DynamicData* data, ft::MemberId id, ft::DynamicType_ptr type) {
  type = resolve(type);
  Node n;
  // The getters that return a status (the others throw on a mismatch): a value that cannot be
  // read prints as null.
  auto scalar = [&](auto value, auto getter) {
    n.text = (data->*getter)(value, id) == ReturnCode_t::RETCODE_OK ? std::to_string(value) : std::string("null");
  };
  switch (type->get_kind()) {
    case ft::TK_BOOLEAN: {
      bool v = false;
      n.text = data->get_bool_value(v, id) == ReturnCode_t::RETCODE_OK ? (v ? "true" : "false") : "null";
      break;
    }
    case ft::TK_BYTE: {
      ft::octet v = 0;
      n.text = data->get_byte_value(v, id) == ReturnCode_t::RETCODE_OK ? std::to_string(static_cast<unsigned>(v)) : "null";
      break;
    }
    case ft::TK_CHAR8: {
      char v = 0;
      n.text = data->get_char8_value(v, id) == ReturnCode_t::RETCODE_OK ? quote(std::string(1, v)) : "null";
      break;
    }
    case ft::TK_INT16: scalar(std::int16_t{}, static_cast<ReturnCode_t (ft::DynamicData::*)(std::int16_t&, ft::MemberId) const>(&ft::DynamicData::get_int16_value)); break;
    case ft::TK_UINT16: scalar(std::uint16_t{}, static_cast<ReturnCode_t (ft::DynamicData::*)(std::uint16_t&, ft::MemberId) const>(&ft::DynamicData::get_uint16_value)); break;
    case ft::TK_INT32: scalar(std::int32_t{}, static_cast<ReturnCode_t (ft::DynamicData::*)(std::int32_t&, ft::MemberId) const>(&ft::DynamicData::get_int32_value)); break;
    case ft::TK_UINT32: scalar(std::uint32_t{}, static_cast<ReturnCode_t (ft::DynamicData::*)(std::uint32_t&, ft::MemberId) const>(&ft::DynamicData::get_uint32_value)); break;
    case ft::TK_INT64: scalar(std::int64_t{}, static_cast<ReturnCode_t (ft::DynamicData::*)(std::int64_t&, ft::MemberId) const>(&ft::DynamicData::get_int64_value)); break;
    case ft::TK_UINT64: scalar(std::uint64_t{}, static_cast<ReturnCode_t (ft::DynamicData::*)(std::uint64_t&, ft::MemberId) const>(&ft::DynamicData::get_uint64_value)); break;
    case ft::TK_FLOAT32: {
      float v = 0;
      n.text = data->get_float32_value(v, id) == ReturnCode_t::RETCODE_OK ? number(v) : "null";
      break;
    }
    case ft::TK_FLOAT64: {
      double v = 0;
      n.text = data->get_float64_value(v, id) == ReturnCode_t::RETCODE_OK ? number(v) : "null";
      break;
    }
    case ft::TK_STRING8: {
      std::string v;
      n.text = data->get_string_value(v, id) == ReturnCode_t::RETCODE_OK ? quote(v) : "null";
      break;
    }
    case ft::TK_ENUM: {
      std::string name;
      std::uint32_t v = 0;
      if (data->get_enum_value(name, id) == ReturnCode_t::RETCODE_OK) n.text = quote(name);
      else if (data->get_enum_value(v, id) == ReturnCode_t::RETCODE_OK) n.text = std::to_string(v);
      else n.text = "null";
      break;
    }
    case ft::TK_STRUCTURE: {
      ft::DynamicData* sub = data->loan_value(id);
      if (!sub) return Node{Node::kScalar, "null", {}, 0};
      n = walk_struct(sub, type);
      data->return_loaned_value(sub);
      break;
    }
    case ft::TK_ARRAY:
    case ft::TK_SEQUENCE: {
      ft::DynamicData* sub = data->loan_value(id);
      if (!sub) return Node{Node::kScalar, "null", {}, 0};
      const ft::DynamicType_ptr element = type->get_descriptor()->get_element_type();
      n.kind = Node::kList;
      // An array's length is its bound; a sequence's, what it holds. Elements by index.
      const std::uint32_t items =
          type->get_kind() == ft::TK_ARRAY ? type->get_descriptor()->get_total_bounds() : sub->get_item_count();
      for (std::uint32_t i = 0; i < items; ++i) {
        if (n.children.size() >= max_array) {
          n.omitted = items - i;
          break;
        }
        n.children.emplace_back("", walk_value(sub, static_cast<ft::MemberId>(i), element));
      }
      data->return_loaned_value(sub);
      break;
    }
    default: n.text = quote("<kind " + std::to_string(static_cast<int>(type->get_kind())) + ">"); break;
  }
  return n;
}

Node walk_struct(ft::DynamicData* data, const ft::DynamicType_ptr& type) {
  Node n;
  n.kind = Node::kObject;
  std::map<ft::MemberId, ft::DynamicTypeMember*> members;
  type->get_all_members(members);
  for (const auto& [id, member] : members)
    n.children.emplace_back(member->get_name(), walk_value(data, id, member->get_descriptor()->get_type()));
  return n;
}

// The sub-node at a dotted path ("puck.x_m"), or nullptr.
const Node* at_path(const Node& root, const std::string& path) {
  const Node* n = &root;
  std::stringstream ss(path);
  std::string part;
  while (std::getline(ss, part, '.')) {
    if (n->kind != Node::kObject) return nullptr;
    const Node* next = nullptr;
    for (const auto& [name, child] : n->children)
      if (name == part) next = &child;
    if (!next) return nullptr;
    n = next;
  }
  return n;
}

void to_json(const Node& n, std::string& out) {
  if (n.kind == Node::kScalar) {
    out += n.text;
    return;
  }
  out += n.kind == Node::kObject ? "{" : "[";
  bool first = true;
  for (const auto& [name, child] : n.children) {
    if (!first) out += ",";
    first = false;
    if (n.kind == Node::kObject) out += quote(name) + ":";
    to_json(child, out);
  }
  if (n.omitted) out += std::string(first ? "" : ",") + quote("... " + std::to_string(n.omitted) + " more");
  out += n.kind == Node::kObject ? "}" : "]";
}

void to_yaml(const Node& n, int indent, std::string& out) {
  const std::string pad(static_cast<std::size_t>(indent), ' ');
  for (const auto& [name, child] : n.children) {
    out += pad + (n.kind == Node::kObject ? name + ":" : "-");
    if (child.kind == Node::kScalar) {
      out += " " + child.text + "\n";
    } else if (child.kind == Node::kList && !child.children.empty() && child.children.front().second.kind == Node::kScalar) {
      std::string flow;
      to_json(child, flow);  // a list of numbers on one line: [1, 2, 3]
      out += " " + flow + "\n";
    } else if (child.children.empty()) {
      out += child.kind == Node::kObject ? " {}\n" : " []\n";
    } else {
      out += "\n";
      to_yaml(child, indent + 2, out);
    }
  }
}

int run(dds::ServiceContext& ctx, const EchoConfig&) {
  std::string topic;
  dds::for_each_topic([&](const auto& spec) {
    const std::string full = spec.name;
    if (full == topic_name || full.substr(full.rfind('/') + 1) == topic_name) topic = full;
  });
  if (topic.empty()) {
    std::fprintf(stderr, "airhockey echo: no topic '%s' (airhockey topics lists them)\n", topic_name.c_str());
    return 2;
  }
  if (format != "yaml" && format != "json") {
    std::fprintf(stderr, "airhockey echo: --format must be yaml or json\n");
    return 2;
  }
  std::vector<std::string> fields;
  {
    std::stringstream ss(field_list);
    std::string f;
    while (std::getline(ss, f, ','))
      if (!f.empty()) fields.push_back(f);
  }

  std::mutex mutex;
  std::uint64_t printed = 0;
  bool done = false;
  std::shared_ptr<void> reader;
  std::string problem;
  dds::for_each_topic([&](const auto& spec) {
    using Msg = typename std::decay_t<decltype(spec)>::Message;
    if (topic != spec.name) return;
    // The type's description, as fastddsgen registered it (-typeobject): constructing a message
    // registers its IDL file's types.
    { const Msg registers_the_types; (void)registers_the_types; }
    const std::string type_name = std::string("airhockey::msgs::") + dds::MessageTraits<Msg>::type_name;
    auto* factory = ft::TypeObjectFactory::get_instance();
    const ft::TypeIdentifier* id = factory->get_type_identifier(type_name, true);
    const ft::TypeObject* object = factory->get_type_object(type_name, true);
    ft::DynamicType_ptr dyn;
    if (id && object) dyn = factory->build_dynamic_type(type_name, id, object);
    if (!dyn) {
      problem = "no type description registered for " + type_name;
      return;
    }
    auto pubsub = std::make_shared<ft::DynamicPubSubType>(dyn);
    const auto self = static_cast<std::uint32_t>(getpid());
    auto r = ctx.participant.create_reader(spec, [&, dyn, pubsub, self](const Msg& m) {
      if constexpr (std::is_same_v<Msg, msgs::Heartbeat>) {
        if (m.pid() == self) return;
      }
      const std::vector<std::uint8_t> bytes = to_cdr(m);
      eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size()));
      std::memcpy(payload.data, bytes.data(), bytes.size());
      payload.length = static_cast<std::uint32_t>(bytes.size());
      ft::DynamicData* data = ft::DynamicDataFactory::get_instance()->create_data(dyn);
      std::string text;
      if (data && pubsub->deserialize(&payload, data)) {
        const Node root = walk_struct(data, dyn);
        Node shown;
        shown.kind = Node::kObject;
        if (fields.empty()) {
          shown = root;
        } else {
          for (const auto& f : fields)
            if (const Node* n = at_path(root, f)) shown.children.emplace_back(f, *n);
        }
        if (format == "json") {
          to_json(shown, text);
          text += "\n";
        } else {
          to_yaml(shown, 0, text);
          text += "---\n";
        }
      }
      if (data) ft::DynamicDataFactory::get_instance()->delete_data(data);
      std::lock_guard<std::mutex> lock(mutex);
      if (done || text.empty()) return;
      std::fwrite(text.data(), 1, text.size(), stdout);
      std::fflush(stdout);
      if (count && ++printed >= count) {
        done = true;
        ctx.shutdown.request();
      }
    });
    reader = std::shared_ptr<void>(r.release(), [](void* p) { delete static_cast<dds::Reader<Msg>*>(p); });
  });
  if (!problem.empty()) {
    std::fprintf(stderr, "airhockey echo: %s\n", problem.c_str());
    return 1;
  }
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "echo " + topic);
  ctx.shutdown.wait();
  reader.reset();
  return 0;
}

}  // namespace airhockey::status

int main(int argc, char** argv) {
  using namespace airhockey::status;
  return airhockey::dds::run_service<EchoConfig>(
      "echo", argc, argv, run,
      [](CLI::App& app) {
        app.add_option("topic", topic_name, "topic name, full or its last part")->required();
        app.add_option("--format", format, "yaml (documents) or json (one line per sample)");
        app.add_option("--fields", field_list, "comma-separated dotted fields to print (default: all)");
        app.add_option("--count", count, "stop after this many samples (0: at Ctrl-C)");
        app.add_option("--max-array", max_array, "print at most this many elements of an array or sequence");
      },
      /*config_required=*/false);
}
