#pragma once
// Typed configuration from YAML files, with validation.
//
// A config is a plain struct with defaults in its declaration and a free function
//   void read_config(airhockey::config::Node& node, MyConfig& c);
// found by argument-dependent lookup, that names every key it accepts:
//   node.optional("rate_hz", c.rate_hz, config::Range{1.0, 1000.0});
//   node.required("name", c.name);
// load_config_file<MyConfig>(path) reads the file, calls read_config, and then rejects every key
// that no read_config asked for. Every error is a ConfigError whose message names the file, the
// key path (dotted, with [i] for sequence items), the line, and what was expected.

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace airhockey::config {

/// Thrown for every configuration problem; what() is the full, human-readable message.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, std::string key, std::string problem);
  const std::string& file() const { return file_; }
  /// Dotted key path, e.g. "safety.beta" or "services[2].name"; empty for whole-file errors.
  const std::string& key() const { return key_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_, key_, problem_;
};

/// Closed interval check for numbers; either end may be left open with +-infinity.
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool contains(double v) const { return v >= min && v <= max; }
};

/// The value must be one of these strings.
struct OneOf {
  std::vector<std::string> choices;
};

class Node;

namespace detail {
template <typename T, typename = void>
struct has_read_config : std::false_type {};
template <typename T>
struct has_read_config<T, std::void_t<decltype(read_config(std::declval<Node&>(), std::declval<T&>()))>>
    : std::true_type {};
template <typename T>
struct is_vector : std::false_type {};
template <typename T, typename A>
struct is_vector<std::vector<T, A>> : std::true_type {};
template <typename T>
struct is_array : std::false_type {};
template <typename T, std::size_t N>
struct is_array<std::array<T, N>> : std::true_type {};
template <typename T>
struct is_optional : std::false_type {};
template <typename T>
struct is_optional<std::optional<T>> : std::true_type {};
}  // namespace detail

/// A view of one YAML node with its file and key path; tracks which map keys were read.
class Node {
 public:
  Node(YAML::Node yaml, std::string file, std::string path);

  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  const YAML::Node& yaml() const { return yaml_; }
  bool has(std::string_view key) const;

  /// Reads `key` into `value` if present; otherwise `value` keeps its default.
  template <typename T>
  Node& optional(std::string_view key, T& value) {
    if (has(key)) read_into(key, value);
    else mark_read(key);
    return *this;
  }
  template <typename T>
  Node& optional(std::string_view key, T& value, const Range& range) {
    optional(key, value);
    check_range(key, value, range);
    return *this;
  }
  Node& optional(std::string_view key, std::string& value, const OneOf& choices);

  /// Reads `key` into `value`; a missing key is an error.
  template <typename T>
  Node& required(std::string_view key, T& value) {
    if (!has(key)) fail(key, "missing required key");
    read_into(key, value);
    return *this;
  }
  template <typename T>
  Node& required(std::string_view key, T& value, const Range& range) {
    required(key, value);
    check_range(key, value, range);
    return *this;
  }
  Node& required(std::string_view key, std::string& value, const OneOf& choices);

  /// Throws a ConfigError for `key` (relative to this node) with `problem`.
  [[noreturn]] void fail(std::string_view key, const std::string& problem) const;

  /// Rejects every map key that was not read. Called by load_config_* and for nested structs.
  void reject_unknown_keys() const;

  /// Converts this node itself into T (scalars, sequences, nested configs).
  template <typename T>
  void get(T& value);

 private:
  template <typename T>
  void read_into(std::string_view key, T& value) {
    mark_read(key);
    Node child(yaml_[std::string(key)], file_, join(key));
    child.get(value);
  }
  template <typename T>
  void check_range(std::string_view key, const T& value, const Range& range) const {
    if constexpr (std::is_arithmetic_v<T>) {
      check_scalar_range(key, static_cast<double>(value), range);
    } else if constexpr (detail::is_vector<T>::value || detail::is_array<T>::value) {
      for (std::size_t i = 0; i < value.size(); ++i)
        check_scalar_range(std::string(key) + "[" + std::to_string(i) + "]",
                           static_cast<double>(value[i]), range);
    } else if constexpr (detail::is_optional<T>::value) {
      if (value) check_range(key, *value, range);
    } else {
      static_assert(std::is_arithmetic_v<T>, "Range applies to numbers and lists of numbers");
    }
  }
  void check_scalar_range(std::string_view key, double v, const Range& range) const;
  void mark_read(std::string_view key) { read_keys_->insert(std::string(key)); }
  std::string join(std::string_view key) const;
  [[noreturn]] void fail_here(const std::string& problem) const;
  std::string scalar_text() const;

  void get_scalar(bool& v);
  void get_scalar(double& v);
  void get_scalar(float& v);
  void get_scalar(std::int64_t& v);
  void get_scalar(std::string& v);

  YAML::Node yaml_;
  std::string file_;
  std::string path_;
  std::shared_ptr<std::set<std::string>> read_keys_;
};

template <typename T>
void Node::get(T& value) {
  if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, double> || std::is_same_v<T, float> ||
                std::is_same_v<T, std::string> || std::is_same_v<T, std::int64_t>) {
    get_scalar(value);
  } else if constexpr (std::is_integral_v<T>) {
    std::int64_t wide = 0;
    get_scalar(wide);
    bool out_of_range = false;
    if constexpr (std::is_signed_v<T>) {
      out_of_range = wide < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
                     wide > static_cast<std::int64_t>(std::numeric_limits<T>::max());
    } else {
      out_of_range = wide < 0 || static_cast<std::uint64_t>(wide) > std::numeric_limits<T>::max();
    }
    if (out_of_range)
      fail_here("expected an integer in [" + std::to_string(std::numeric_limits<T>::min()) + ", " +
                std::to_string(std::numeric_limits<T>::max()) + "], got " + scalar_text());
    value = static_cast<T>(wide);
  } else if constexpr (detail::is_optional<T>::value) {
    typename T::value_type inner{};
    get(inner);
    value = inner;
  } else if constexpr (detail::is_vector<T>::value) {
    if (!yaml_.IsSequence()) fail_here("expected a list");
    value.clear();
    for (std::size_t i = 0; i < yaml_.size(); ++i) {
      Node item(yaml_[i], file_, path_ + "[" + std::to_string(i) + "]");
      typename T::value_type element{};
      item.get(element);
      value.push_back(std::move(element));
    }
  } else if constexpr (detail::is_array<T>::value) {
    if (!yaml_.IsSequence() || yaml_.size() != value.size())
      fail_here("expected a list of " + std::to_string(value.size()) + " values");
    for (std::size_t i = 0; i < value.size(); ++i) {
      Node item(yaml_[i], file_, path_ + "[" + std::to_string(i) + "]");
      item.get(value[i]);
    }
  } else if constexpr (detail::has_read_config<T>::value) {
    if (!yaml_.IsMap()) fail_here("expected a map of keys");
    read_config(*this, value);
    reject_unknown_keys();
  } else {
    static_assert(detail::has_read_config<T>::value,
                  "no read_config(Node&, T&) found for this config type");
  }
}

/// Parses YAML text (named `file` in messages) into T; unknown keys are errors.
template <typename T>
T load_config_string(const std::string& text, const std::string& file);

/// Loads a YAML file into T; missing file, bad YAML, missing key, wrong type, out-of-range value
/// and unknown keys are all ConfigErrors.
template <typename T>
T load_config_file(const std::string& path);

/// Parses a whole YAML document, throwing ConfigError on a missing file or a syntax error.
YAML::Node parse_yaml_file(const std::string& path);
YAML::Node parse_yaml_string(const std::string& text, const std::string& file);

/// Reads an already parsed document; an empty document counts as an empty map.
template <typename T>
T load_config_node(YAML::Node yaml, const std::string& file) {
  if (yaml.IsNull()) yaml = YAML::Node(YAML::NodeType::Map);
  Node root(yaml, file, "");
  T value{};
  root.get(value);
  return value;
}

template <typename T>
T load_config_string(const std::string& text, const std::string& file) {
  return load_config_node<T>(parse_yaml_string(text, file), file);
}

template <typename T>
T load_config_file(const std::string& path) {
  return load_config_node<T>(parse_yaml_file(path), path);
}

}  // namespace airhockey::config
