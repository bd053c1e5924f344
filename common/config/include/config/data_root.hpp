#pragma once
// Where the project's data files are: configs/, the shipped policy, the MuJoCo models. One answer
// for every program and library:
//   1. $AIRHOCKEY_SOURCE_DIR, if set;
//   2. <program's folder>/../share/airhockey, if it holds configs/ (an installed package:
//      /usr/bin/airhockey-* and /usr/share/airhockey, laid out as the repository), so that an
//      installed program uses its own files even where a checkout exists;
//   3. else the source tree the program was built from (a build tree: build/bin/..).
// Paths under the root keep the repository's layout ("configs/sim", "common/physics/models").
#include <string>

namespace airhockey::config {

/// The data root, resolved as above (once per process).
const std::string& data_root();

/// data_root() + "/" + relative.
std::string data_path(const std::string& relative);

}  // namespace airhockey::config
