// docs/topics.md and topics.hpp describe the same topics: names, types, rates, QoS classes.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "dds/topics.hpp"
#include "runtime/service_options.hpp"

namespace airhockey::dds {
namespace {

struct Row {
  std::string type, rate, qos;
};

std::string strip(std::string s) {
  const auto not_space = [](char c) { return c != ' ' && c != '`'; };
  while (!s.empty() && !not_space(s.front())) s.erase(s.begin());
  while (!s.empty() && !not_space(s.back())) s.pop_back();
  return s;
}

std::map<std::string, Row> read_table() {
  std::ifstream in(runtime::source_dir() + "/docs/topics.md");
  EXPECT_TRUE(in.good()) << "docs/topics.md not found";
  std::map<std::string, Row> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("| `airhockey/", 0) != 0) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line.substr(1));
    std::string cell;
    while (std::getline(ss, cell, '|')) cells.push_back(strip(cell));
    EXPECT_GE(cells.size(), 6u) << line;
    if (cells.size() < 6) continue;
    EXPECT_EQ(rows.count(cells[0]), 0u) << "duplicate row " << cells[0];
    rows[cells[0]] = Row{cells[1], cells[4], cells[5]};
  }
  return rows;
}

std::string rate_text(double hz) {
  if (hz == 0.0) return "event";
  std::ostringstream os;
  os << hz << " Hz";
  return os.str();
}

TEST(TopicTable, DocsMatchTheCode) {
  auto rows = read_table();
  std::set<std::string> names;
  for_each_topic([&](const auto& spec) {
    using Msg = typename std::decay_t<decltype(spec)>::Message;
    SCOPED_TRACE(spec.name);
    EXPECT_TRUE(names.insert(spec.name).second) << "topic name used twice";
    auto it = rows.find(spec.name);
    ASSERT_NE(it, rows.end()) << "topic missing from docs/topics.md";
    EXPECT_EQ(it->second.type, MessageTraits<Msg>::type_name);
    EXPECT_EQ(it->second.rate, rate_text(spec.rate_hz));
    EXPECT_EQ(it->second.qos, qos_class_name(spec.qos));
    rows.erase(it);
  });
  for (const auto& [name, row] : rows) ADD_FAILURE() << "docs/topics.md lists an unknown topic " << name;
}

}  // namespace
}  // namespace airhockey::dds
