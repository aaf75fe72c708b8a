#pragma once
// obms_test::TempDir: a fresh directory under the system temp dir
// (std::filesystem::temp_directory_path(), so $TMPDIR is honoured), created
// with mkdtemp and removed with everything in it when the object goes away.
//
//   obms_test::TempDir dir;                   // /tmp/obms-test-XXXXXX
//   obms_test::TempDir dir("obms-store");     // /tmp/obms-store-XXXXXX
//   dir.dir()                                 // the directory, a path
//   dir.file("obms.db")                       // a name inside it (not created)
//   dir.write("token", "s3cret\n", 0600)      // writes a file, returns its name
//
// Header only; include as "tests/support/temp_dir.hpp".

#include <stdlib.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>

namespace obms_test {

class TempDir {
 public:
  /// Creates `<temp dir>/<prefix>-XXXXXX`; throws std::runtime_error when it cannot.
  explicit TempDir(std::string_view prefix = "obms-test") {
    std::string tmpl = (std::filesystem::temp_directory_path() / (std::string(prefix) + "-XXXXXX")).string();
    if (::mkdtemp(tmpl.data()) == nullptr) {
      throw std::runtime_error("mkdtemp " + tmpl + ": " + std::strerror(errno));
    }
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  TempDir(TempDir&&) = delete;
  TempDir& operator=(TempDir&&) = delete;

  /// The directory itself.
  [[nodiscard]] const std::filesystem::path& dir() const noexcept { return path_; }
  /// The name of `name` inside the directory (nothing is created).
  [[nodiscard]] std::string file(const std::string& name) const { return (path_ / name).string(); }
  /// Writes `text` to `name` inside the directory with permissions `mode`
  /// (0600 by default: only the owner may read it); returns the file's name.
  std::string write(const std::string& name, std::string_view text, mode_t mode = 0600) const {
    const std::string p = file(name);
    {
      std::ofstream out(p, std::ios::binary | std::ios::trunc);
      out.write(text.data(), static_cast<std::streamsize>(text.size()));
      if (!out) throw std::runtime_error("cannot write " + p);
    }
    if (::chmod(p.c_str(), mode) != 0) throw std::runtime_error("chmod " + p + ": " + std::strerror(errno));
    return p;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace obms_test
