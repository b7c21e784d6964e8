#include "test_support.h"

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

namespace svkit::test {

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  auto base = std::filesystem::temp_directory_path();
  for (int attempt = 0; attempt < 100; ++attempt) {
    auto candidate = base / ("svkit_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    if (std::filesystem::create_directory(candidate)) {
      path_ = candidate;
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary folder");
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::filesystem::path data_path(const std::string& relative) { return std::filesystem::path(SVKIT_DATA_DIR) / relative; }

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

CommandResult run_svkit(const std::string& args) {
  TempDir tmp;
  const auto out = tmp / "stdout";
  const auto err = tmp / "stderr";
  const std::string cmd = std::string("'") + SVKIT_CLI + "' " + args + " >'" + out.string() + "' 2>'" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_file(out);
  r.err = read_file(err);
  return r;
}

namespace {

// Every folder (as "<folder>") and every file (its bytes) under `dir`, by path.
std::map<std::string, std::string> folder_contents(const std::filesystem::path& dir) {
  std::map<std::string, std::string> contents;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    contents[e.path().lexically_relative(dir).string()] = e.is_directory() ? "<folder>" : read_file(e.path());
  return contents;
}

}  // namespace

CommandResult expect_failed_run_changes_nothing(const std::filesystem::path& dir, const std::string& args,
                                                int exit_code, const std::vector<std::filesystem::path>& paths,
                                                const std::string& text) {
  for (const auto& p : paths) std::ofstream(p, std::ios::binary) << text;
  const auto before = folder_contents(dir);
  CommandResult r = run_svkit(args);
  EXPECT_EQ(r.exit_code, exit_code) << args << "\n" << r.err;
  const auto after = folder_contents(dir);
  for (const auto& [name, bytes] : after) {
    const auto it = before.find(name);
    if (it == before.end())
      ADD_FAILURE() << args << "\nleft a new " << (bytes == "<folder>" ? "folder " : "file ") << name;
    else if (it->second != bytes)
      ADD_FAILURE() << args << "\nchanged " << name;
  }
  for (const auto& [name, bytes] : before)
    if (!after.contains(name)) ADD_FAILURE() << args << "\nremoved " << name;
  return r;
}

std::string q(const std::filesystem::path& p) {
  std::string s(1, '\'');  // (not "'" + ...: GCC 12 warns falsely, -Wrestrict)
  s += p.string();
  s += '\'';
  return s;
}

}  // namespace svkit::test
