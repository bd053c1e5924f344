// airhockey-security (also `airhockey security`): the lab's DDS Security documents, made from the
// access table (common/dds/include/dds/access.hpp).
//
//   airhockey security documents --out DIR [--domains 0-232] [--not-before T] [--not-after T]
//                                [--test-identities] [--organisation O] [--country C]
//       writes DIR/governance.xml, DIR/identities/<identity>/permissions.xml and DIR/identities.txt
//       (one line per identity: name, openssl subject). deploy/security/make-pki.sh calls it, then
//       makes a certificate per identity and signs the documents with the permissions CA.
//   airhockey security table [--test-identities]
//       the access table as markdown (identity, programs, publishes, subscribes).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>

#include <CLI/CLI.hpp>

#include "dds/access.hpp"

namespace {

namespace fs = std::filesystem;
namespace access = airhockey::dds::access;

void write_file(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + ("`" + x + "`");
  return s.empty() ? "-" : s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"airhockey security: the lab's DDS Security governance and permissions documents"};
  app.require_subcommand(1);
  std::string out_dir, domains = "0-232", not_before = "2026-01-01T00:00:00", not_after = "2036-01-01T00:00:00";
  bool test_identities = false;
  access::Subject subject;
  auto* documents = app.add_subcommand("documents", "write governance.xml and every identity's permissions.xml");
  documents->add_option("--out", out_dir, "the security folder")->required();
  documents->add_option("--domains", domains, "domain ids the documents cover, MIN-MAX");
  documents->add_option("--not-before", not_before, "permissions valid from (UTC, YYYY-MM-DDThh:mm:ss)");
  documents->add_option("--not-after", not_after, "permissions valid until (UTC, YYYY-MM-DDThh:mm:ss)");
  documents->add_flag("--test-identities", test_identities, "also the tests' identities (test_agent, safety_client)");
  documents->add_option("--organisation", subject.organisation, "the certificates' O");
  documents->add_option("--country", subject.country, "the certificates' C");
  auto* table = app.add_subcommand("table", "print the access table (markdown)");
  table->add_flag("--test-identities", test_identities, "also the tests' identities");
  CLI11_PARSE(app, argc, argv);

  if (table->parsed()) {
    std::cout << "| identity | programs | publishes (and the heartbeat) | subscribes |\n|---|---|---|---|\n";
    for (const auto& id : access::identities()) {
      if (id.test_only && !test_identities) continue;
      std::cout << "| `" << id.name << "` | " << joined(id.programs) << " | " << joined(id.publish) << " | "
                << joined(id.subscribe) << " |\n";
    }
    return 0;
  }

  const std::regex range_re(R"((\d+)-(\d+))"), time_re(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d)");
  std::smatch m;
  if (!std::regex_match(domains, m, range_re)) {
    std::cerr << "--domains: expected MIN-MAX, got '" << domains << "'\n";
    return 2;
  }
  access::DomainRange range{std::stoi(m[1]), std::stoi(m[2])};
  if (range.min > range.max || range.max > 232) {
    std::cerr << "--domains: " << domains << " is not a range within 0-232\n";
    return 2;
  }
  for (const auto* t : {&not_before, &not_after})
    if (!std::regex_match(*t, time_re)) {
      std::cerr << "validity: expected YYYY-MM-DDThh:mm:ss, got '" << *t << "'\n";
      return 2;
    }
  try {
    const fs::path out(out_dir);
    write_file(out / "governance.xml", access::governance_xml(range));
    std::string list;
    int n = 0;
    for (const auto& id : access::identities()) {
      if (id.test_only && !test_identities) continue;
      write_file(out / "identities" / id.name / "permissions.xml",
                 access::permissions_xml(id, range, {not_before, not_after}, subject));
      list += id.name + " " + access::openssl_subject(id.name, subject) + "\n";
      ++n;
    }
    write_file(out / "identities.txt", list);
    std::cout << "governance and " << n << " permissions documents (domains " << range.min << "-" << range.max
              << ") in " << out.string() << "\n";
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  return 0;
}
