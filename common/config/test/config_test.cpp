// One test per configuration error path: each message names the file, the key, and what was
// expected.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "config/config.hpp"

namespace demo {
struct Limits {
  double velocity_limit_rad_s = 1.0;
  std::vector<double> gains{1.0, 2.0};
};
struct ServiceConfig {
  std::string name;
  int rate_hz = 50;
  bool enabled = true;
  std::string slack = "exponential";
  Limits limits;
  std::optional<double> timeout_s;
};
void read_config(airhockey::config::Node& n, Limits& c) {
  n.optional("velocity_limit_rad_s", c.velocity_limit_rad_s, airhockey::config::Range{0.0, 10.0});
  n.optional("gains", c.gains, airhockey::config::Range{0.0, 1e4});
}
void read_config(airhockey::config::Node& n, ServiceConfig& c) {
  n.required("name", c.name);
  n.optional("rate_hz", c.rate_hz, airhockey::config::Range{1, 1000});
  n.optional("enabled", c.enabled);
  n.optional("slack", c.slack, airhockey::config::OneOf{{"linear", "exponential"}});
  n.optional("limits", c.limits);
  n.optional("timeout_s", c.timeout_s);
}
}  // namespace demo

namespace {
using airhockey::config::ConfigError;
using airhockey::config::load_config_file;
using airhockey::config::load_config_string;

std::string write_temp(const std::string& text) {
  char name[] = "/tmp/airhockey_config_testXXXXXX";
  const int fd = mkstemp(name);
  EXPECT_GE(fd, 0);
  std::FILE* f = fdopen(fd, "w");
  std::fputs(text.c_str(), f);
  std::fclose(f);
  return name;
}

ConfigError expect_error(const std::string& text) {
  const std::string path = write_temp(text);
  try {
    load_config_file<demo::ServiceConfig>(path);
  } catch (const ConfigError& e) {
    std::remove(path.c_str());
    EXPECT_EQ(e.file(), path);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    return e;
  }
  std::remove(path.c_str());
  ADD_FAILURE() << "no ConfigError for:\n" << text;
  return ConfigError("", "", "");
}

TEST(Config, LoadsValuesAndKeepsDefaults) {
  const auto c = load_config_string<demo::ServiceConfig>(
      "name: safety\nrate_hz: 100\nlimits: {gains: [3, 4, 5]}\ntimeout_s: 0.04\n", "inline.yaml");
  EXPECT_EQ(c.name, "safety");
  EXPECT_EQ(c.rate_hz, 100);
  EXPECT_TRUE(c.enabled);
  EXPECT_EQ(c.slack, "exponential");
  EXPECT_DOUBLE_EQ(c.limits.velocity_limit_rad_s, 1.0);
  ASSERT_EQ(c.limits.gains.size(), 3u);
  EXPECT_DOUBLE_EQ(c.limits.gains[2], 5.0);
  ASSERT_TRUE(c.timeout_s.has_value());
  EXPECT_DOUBLE_EQ(*c.timeout_s, 0.04);
}

TEST(Config, IntegersOfEveryWidthAndSign) {
  struct Ints {
    int device = 0;
    std::uint32_t count = 0;
    std::uint64_t seed = 0;
  };
  const auto parse = [](const std::string& text) {
    airhockey::config::Node node(airhockey::config::parse_yaml_string(text, "ints.yaml"), "ints.yaml", "");
    Ints v;
    node.required("device", v.device).required("count", v.count).required("seed", v.seed);
    node.reject_unknown_keys();
    return v;
  };
  const Ints v = parse("device: -1\ncount: 4000000000\nseed: 9007199254740993\n");
  EXPECT_EQ(v.device, -1);
  EXPECT_EQ(v.count, 4000000000u);
  EXPECT_EQ(v.seed, 9007199254740993ull);
  EXPECT_THROW(parse("device: 1\ncount: -1\nseed: 0\n"), ConfigError);
  EXPECT_THROW(parse("device: 3000000000\ncount: 1\nseed: 0\n"), ConfigError);
}

TEST(Config, MissingFileNamesTheFile) {
  try {
    load_config_file<demo::ServiceConfig>("/nonexistent/dir/service.yaml");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/dir/service.yaml");
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
}

TEST(Config, BadYamlNamesFileAndLine) {
  const ConfigError e = expect_error("name: safety\nlimits: {gains: [1, 2\n");
  EXPECT_NE(e.problem().find("invalid YAML"), std::string::npos) << e.what();
  EXPECT_NE(e.problem().find("line"), std::string::npos) << e.what();
}

TEST(Config, MissingRequiredKey) {
  const ConfigError e = expect_error("rate_hz: 10\n");
  EXPECT_EQ(e.key(), "name");
  EXPECT_NE(e.problem().find("missing required key"), std::string::npos) << e.what();
}

TEST(Config, WrongTypeNamesExpectedType) {
  const ConfigError e = expect_error("name: a\nrate_hz: fast\n");
  EXPECT_EQ(e.key(), "rate_hz");
  EXPECT_NE(e.problem().find("expected an integer"), std::string::npos) << e.what();
  EXPECT_NE(e.problem().find("'fast'"), std::string::npos) << e.what();
  EXPECT_NE(e.problem().find("line 2"), std::string::npos) << e.what();

  const ConfigError nested = expect_error("name: a\nlimits: {gains: [1, x]}\n");
  EXPECT_EQ(nested.key(), "limits.gains[1]");
  EXPECT_NE(nested.problem().find("expected a number"), std::string::npos) << nested.what();

  const ConfigError boolean = expect_error("name: a\nenabled: maybe\n");
  EXPECT_EQ(boolean.key(), "enabled");
  EXPECT_NE(boolean.problem().find("true or false"), std::string::npos) << boolean.what();

  const ConfigError map = expect_error("name: a\nlimits: 3\n");
  EXPECT_EQ(map.key(), "limits");
  EXPECT_NE(map.problem().find("expected a map"), std::string::npos) << map.what();
}

TEST(Config, OutOfRangeValueNamesTheRange) {
  const ConfigError e = expect_error("name: a\nlimits:\n  velocity_limit_rad_s: 12.5\n");
  EXPECT_EQ(e.key(), "limits.velocity_limit_rad_s");
  EXPECT_NE(e.problem().find("out of range [0, 10]"), std::string::npos) << e.what();

  const ConfigError list = expect_error("name: a\nlimits: {gains: [1, -2]}\n");
  EXPECT_EQ(list.key(), "limits.gains[1]");

  const ConfigError choice = expect_error("name: a\nslack: quadratic\n");
  EXPECT_EQ(choice.key(), "slack");
  EXPECT_NE(choice.problem().find("one of {linear, exponential}"), std::string::npos) << choice.what();

  const ConfigError narrow = expect_error("name: a\nrate_hz: 99999999999\n");
  EXPECT_EQ(narrow.key(), "rate_hz");
}

TEST(Config, NonFiniteNumbersAreRejectedUnlessInRange) {
  const ConfigError nan = expect_error("name: a\nlimits: {velocity_limit_rad_s: .nan}\n");
  EXPECT_EQ(nan.key(), "limits.velocity_limit_rad_s");
  const ConfigError inf = expect_error("name: a\nlimits: {velocity_limit_rad_s: .inf}\n");
  EXPECT_NE(inf.problem().find("out of range"), std::string::npos) << inf.what();
}

TEST(Config, UnknownKeyIsReportedWithItsPath) {
  const ConfigError top = expect_error("name: a\nrate: 10\n");
  EXPECT_EQ(top.key(), "rate");
  EXPECT_NE(top.problem().find("unknown key"), std::string::npos) << top.what();

  const ConfigError nested = expect_error("name: a\nlimits: {velocity_limit: 1}\n");
  EXPECT_EQ(nested.key(), "limits.velocity_limit");
  EXPECT_NE(nested.problem().find("unknown key"), std::string::npos) << nested.what();
}

TEST(Config, EmptyFileStillNeedsRequiredKeys) {
  const ConfigError e = expect_error("# nothing here\n");
  EXPECT_EQ(e.key(), "name");
  EXPECT_NE(e.problem().find("missing required key"), std::string::npos) << e.what();
}
}  // namespace
