#pragma once
// Files that survive a crash or a power cut: written whole or not at all.
#include <optional>
#include <string>

namespace airhockey::runtime {

/// Writes `text` to path + ".tmp", fsyncs it, renames it over `path` and fsyncs the folder, so
/// that after a crash `path` holds either the old or the new text, never a part. Throws
/// std::runtime_error naming the path when any step fails (the old file is then untouched).
void write_file_durably(const std::string& path, const std::string& text);

/// The same for a file another writer has written whole to `tmp` (a LibTorch archive): fsyncs
/// it, renames it over `path` and fsyncs the folder. Throws std::runtime_error naming the path
/// when any step fails (`tmp` is then removed and the old file untouched).
void rename_durably(const std::string& tmp, const std::string& path);

/// The whole file, or nothing when it does not exist. Throws std::runtime_error naming the path
/// when it exists but cannot be read.
std::optional<std::string> read_file_if_exists(const std::string& path);

}  // namespace airhockey::runtime
