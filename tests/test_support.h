#pragma once
// Helpers for svkit tests: unique temporary folders, data paths, running the CLI.
#include <filesystem>
#include <string>
#include <vector>

namespace svkit::test {

/// A fresh folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  [[nodiscard]] std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

/// data/<relative>
[[nodiscard]] std::filesystem::path data_path(const std::string& relative);

struct CommandResult {
  int exit_code = -1;
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};

/// Runs the svkit CLI with `args` (a shell-quoted string) and captures output.
[[nodiscard]] CommandResult run_svkit(const std::string& args);

/// Whole file as a string (binary).
[[nodiscard]] std::string read_file(const std::filesystem::path& path);

/// `p` in single quotes, for the shell command line of run_svkit.
[[nodiscard]] std::string q(const std::filesystem::path& p);

/// Writes `text` to each of `paths` (outputs a run is expected to keep), then
/// runs svkit with `args` and checks that it exits with `exit_code` and that
/// nothing under `dir` changed: no file or folder added or removed, every
/// file's bytes as before. Returns the run's result.
CommandResult expect_failed_run_changes_nothing(const std::filesystem::path& dir, const std::string& args,
                                                int exit_code, const std::vector<std::filesystem::path>& paths = {},
                                                const std::string& text = "old\n");

}  // namespace svkit::test
