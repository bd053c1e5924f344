// airhockey: the umbrella command. `airhockey <command> [args...]` runs airhockey-<command>
// from the same folder (or $AIRHOCKEY_BIN_DIR / $PATH), like git does.
//
//   airhockey launch MANIFEST ...   start and supervise services
//   airhockey status ...            services alive on the domain, topics and rates
//   airhockey health --config ...   the health monitor service
#include <unistd.h>

#include <iostream>
#include <string>
#include <vector>

#include "launcher/process.hpp"

int main(int argc, char** argv) {
  const std::string usage =
      "usage: airhockey <command> [args...]\n"
      "commands: launch, status, health, and every other airhockey-<command> in the bin folder\n";
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::cout << usage;
    return argc < 2 ? 2 : 0;
  }
  std::string path;
  try {
    path = airhockey::launcher::find_executable(std::string("airhockey-") + argv[1]);
  } catch (const std::exception& e) {
    std::cerr << "airhockey: unknown command '" << argv[1] << "' (" << e.what() << ")\n" << usage;
    return 2;
  }
  std::vector<char*> args{const_cast<char*>(path.c_str())};
  for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  execv(path.c_str(), args.data());
  std::cerr << "airhockey: cannot run " << path << "\n";
  return 127;
}
