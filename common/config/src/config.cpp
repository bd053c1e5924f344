#include "config/config.hpp"

#include <fstream>
#include <sstream>

namespace airhockey::config {

namespace {
std::string format_message(const std::string& file, const std::string& key, const std::string& problem) {
  std::string msg = file.empty() ? std::string("<config>") : file;
  if (!key.empty()) msg += ": key '" + key + "'";
  msg += ": " + problem;
  return msg;
}

std::string line_suffix(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  if (mark.line < 0) return "";
  return " (line " + std::to_string(mark.line + 1) + ")";
}
}  // namespace

ConfigError::ConfigError(std::string file, std::string key, std::string problem)
    : std::runtime_error(format_message(file, key, problem)),
      file_(std::move(file)),
      key_(std::move(key)),
      problem_(std::move(problem)) {}

YAML::Node parse_yaml_string(const std::string& text, const std::string& file) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(file, "",
                      "invalid YAML at line " + std::to_string(e.mark.line + 1) + ", column " +
                          std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
}

YAML::Node parse_yaml_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "", "cannot open the file (missing or unreadable)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_yaml_string(buffer.str(), path);
}

Node::Node(YAML::Node yaml, std::string file, std::string path)
    : yaml_(std::move(yaml)),
      file_(std::move(file)),
      path_(std::move(path)),
      read_keys_(std::make_shared<std::set<std::string>>()) {}

bool Node::has(std::string_view key) const {
  if (!yaml_.IsMap()) return false;
  const YAML::Node child = yaml_[std::string(key)];
  return child.IsDefined();
}

std::string Node::join(std::string_view key) const {
  if (path_.empty()) return std::string(key);
  if (!key.empty() && key.front() == '[') return path_ + std::string(key);
  return path_ + "." + std::string(key);
}

void Node::fail(std::string_view key, const std::string& problem) const {
  const YAML::Node child = has(key) ? yaml_[std::string(key)] : yaml_;
  throw ConfigError(file_, join(key), problem + line_suffix(child));
}

void Node::fail_here(const std::string& problem) const {
  throw ConfigError(file_, path_, problem + line_suffix(yaml_));
}

std::string Node::scalar_text() const {
  if (yaml_.IsScalar()) return "'" + yaml_.Scalar() + "'";
  if (yaml_.IsSequence()) return "a list";
  if (yaml_.IsMap()) return "a map";
  return "nothing";
}

void Node::check_scalar_range(std::string_view key, double v, const Range& range) const {
  if (!range.contains(v)) {
    std::ostringstream os;
    os << "value " << v << " is out of range [" << range.min << ", " << range.max << "]";
    fail(key, os.str());
  }
}

Node& Node::optional(std::string_view key, std::string& value, const OneOf& choices) {
  optional(key, value);
  for (const auto& c : choices.choices)
    if (c == value) return *this;
  std::string list;
  for (const auto& c : choices.choices) list += (list.empty() ? "" : ", ") + c;
  fail(key, "expected one of {" + list + "}, got '" + value + "'");
}

Node& Node::required(std::string_view key, std::string& value, const OneOf& choices) {
  if (!has(key)) fail(key, "missing required key");
  return optional(key, value, choices);
}

void Node::reject_unknown_keys() const {
  if (!yaml_.IsMap()) return;
  for (const auto& entry : yaml_) {
    const std::string key = entry.first.as<std::string>();
    if (read_keys_->count(key) == 0)
      throw ConfigError(file_, join(key), "unknown key" + line_suffix(entry.first));
  }
}

void Node::get_scalar(bool& v) {
  if (!yaml_.IsScalar()) fail_here("expected true or false, got " + scalar_text());
  const std::string& s = yaml_.Scalar();
  if (s == "true" || s == "True" || s == "yes" || s == "on") v = true;
  else if (s == "false" || s == "False" || s == "no" || s == "off") v = false;
  else fail_here("expected true or false, got " + scalar_text());
}

void Node::get_scalar(double& v) {
  if (!yaml_.IsScalar()) fail_here("expected a number, got " + scalar_text());
  const std::string& s = yaml_.Scalar();
  // Accept YAML's own spellings of infinity; NaN is never a valid configuration value.
  if (s == ".inf" || s == ".Inf" || s == "+.inf") {
    v = std::numeric_limits<double>::infinity();
    return;
  }
  if (s == "-.inf" || s == "-.Inf") {
    v = -std::numeric_limits<double>::infinity();
    return;
  }
  std::size_t used = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size() || std::isnan(v)) fail_here("expected a number, got " + scalar_text());
}

void Node::get_scalar(float& v) {
  double d = 0.0;
  get_scalar(d);
  v = static_cast<float>(d);
}

void Node::get_scalar(std::int64_t& v) {
  if (!yaml_.IsScalar()) fail_here("expected an integer, got " + scalar_text());
  const std::string& s = yaml_.Scalar();
  std::size_t used = 0;
  try {
    v = std::stoll(s, &used, 10);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size()) fail_here("expected an integer, got " + scalar_text());
}

void Node::get_scalar(std::string& v) {
  if (!yaml_.IsScalar()) fail_here("expected a string, got " + scalar_text());
  v = yaml_.Scalar();
}

}  // namespace airhockey::config
