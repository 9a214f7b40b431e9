// Writing output files atomically: a reader never sees a half-written file.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace gdem::io {

/// The temporary a write of `path` goes through: PATH.tmp.PID.
inline std::string temporary_of(const std::filesystem::path& path) {
  return path.string() + ".tmp." + std::to_string(::getpid());
}
/// Whether a file name is such a temporary (one a killed write left, whatever its process).
inline bool is_temporary(const std::string& name) {
  const auto at = name.rfind(".tmp.");
  return at != std::string::npos && at > 0 && at + 5 < name.size() &&
         name.find_first_not_of("0123456789", at + 5) == std::string::npos;
}

/// Writes `content` to a temporary file beside `path` (temporary_of), flushes it to disk, then
/// renames it over `path` (rename is atomic on POSIX file systems).
inline void write_atomically(const std::filesystem::path& path, const std::string& content) {
  const auto tmp = temporary_of(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + tmp);
    out << content;
    out.flush();
    if (!out) {
      out.close();
      std::filesystem::remove(tmp);
      throw std::runtime_error("error while writing " + tmp);
    }
  }
  if (FILE* f = std::fopen(tmp.c_str(), "rb")) {
    ::fsync(::fileno(f));
    std::fclose(f);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp);
    throw std::runtime_error("cannot rename " + tmp + " to " + path.string() + ": " + ec.message());
  }
}

}  // namespace gdem::io
