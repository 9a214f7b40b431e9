// Checkpoints of a protocol run: when one is due, what stops a run cleanly (SIGINT, SIGTERM),
// and the file that `gdem-run --resume DIR` continues from.
#pragma once

#include <csignal>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "gdem/io/json_reader.hpp"

namespace gdem::protocol {

/// The checkpoint of a run in directory DIR: DIR/checkpoint.json.
inline std::filesystem::path checkpoint_path(const std::filesystem::path& out) {
  return out / "checkpoint.json";
}

namespace detail {
inline volatile std::sig_atomic_t& pending_signal() {
  static volatile std::sig_atomic_t s = 0;
  return s;
}
inline void note_signal(int sig) {
  pending_signal() = sig;
}
}  // namespace detail

/// Makes SIGINT and SIGTERM ask the run to stop: the runner writes a checkpoint at its next
/// safe point (within a few hundred steps; in a compression, within its check_every) and throws
/// Interrupted.
inline void stop_on_signals() {
  std::signal(SIGINT, detail::note_signal);
  std::signal(SIGTERM, detail::note_signal);
}
/// The signal that asked the run to stop, or 0.
inline int stop_requested() {
  return detail::pending_signal();
}

/// A run stopped by a signal after writing its checkpoint.
class Interrupted : public std::runtime_error {
 public:
  Interrupted(int sig, const std::string& what) : std::runtime_error(what), signal_(sig) {}
  int signal() const { return signal_; }

 private:
  int signal_;
};

/// Reads and checks the outline of DIR/checkpoint.json (the runner checks its contents).
inline nlohmann::json read_checkpoint(const std::filesystem::path& out) {
  const auto path = checkpoint_path(out);
  if (!std::filesystem::exists(path))
    throw io::InputError(path.string(), "no checkpoint to resume from");
  auto j = io::read_json_file(path.string(), "checkpoint");
  // (compared as JSON values: a field of another type is simply not the right one)
  if (!j.is_object() || !j.contains("format") || j.at("format") != "gdem-checkpoint" ||
      !j.contains("version") || j.at("version") != 1)
    throw io::InputError(path.string(), "not a gdem checkpoint (version 1)");
  for (const char* key : {"protocol", "base_dir", "stage", "summary", "state"})
    if (!j.contains(key)) throw io::InputError(path.string() + ": $." + key, "is missing");
  return j;
}

}  // namespace gdem::protocol
