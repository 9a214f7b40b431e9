// A run's directory (`gdem-run --out DIR`): the files a run leaves there, found from the
// records it keeps there, so that a fresh run first removes an earlier run's results (an old
// summary.json would read as a complete run, an old state.json would start a protocol that
// names the run with `after`, old time series would sit beside the new ones), and the
// temporaries that a killed run's atomic writes left behind.
#pragma once

#include <cstddef>
#include <filesystem>
#include <set>
#include <string>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>

#include "gdem/io/atomic_file.hpp"
#include "gdem/io/json_reader.hpp"
#include "gdem/protocol/checkpoint.hpp"

namespace gdem::protocol {

namespace detail {
// A file name a record may give: one plain component of the directory, nothing above it.
inline bool own_file_name(const std::string& name) {
  return !name.empty() && name != "." && name != ".." &&
         std::filesystem::path(name).filename().string() == name;
}
// A record as JSON, or null where it is missing or cannot be read (it names nothing then).
inline nlohmann::json record(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return nullptr;
  try {
    return io::read_json_file(file.string(), "record");
  } catch (const io::InputError&) {
    return nullptr;
  }
}
// The files of `out` and of out/snapshots that `keep(dir_is_out, name)` names.
template <class Keep>
void scan(const std::filesystem::path& out, std::set<std::filesystem::path>& files, Keep keep) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const fs::path& dir : {out, out / "snapshots"}) {
    if (!fs::is_directory(dir, ec)) continue;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.is_regular_file(ec) && keep(dir == out, e.path().filename().string()))
        files.insert(e.path());
  }
}
// A snapshot's file name, as Runner::snapshot writes it: "<stage index>-<stage name>-<step,
// 10 digits>-discs.vtp" or "...-contacts.vtp".
inline bool snapshot_name(const std::string& name) {
  const auto digits = [](const std::string& t) {
    return !t.empty() && t.find_first_not_of("0123456789") == std::string::npos;
  };
  for (const std::string kind : {"-discs.vtp", "-contacts.vtp"}) {
    if (name.size() <= kind.size() || name.compare(name.size() - kind.size(), kind.size(), kind))
      continue;
    const std::string stem = name.substr(0, name.size() - kind.size());
    const std::size_t dash = stem.find('-');
    // (the index, a dash, a name of at least one character, a dash, the step)
    return dash != std::string::npos && digits(stem.substr(0, dash)) && stem.size() >= dash + 13 &&
           stem[stem.size() - 11] == '-' && digits(stem.substr(stem.size() - 10));
  }
  return false;
}
}  // namespace detail

/// The files in `out` that a run wrote there, as its records name them:
/// - summary.json, state.json, last_good_state.json, checkpoint.json, discs.pvd, contacts.pvd;
/// - each stage's time series `<k>-<name>.csv`, or a save stage's file, from the stages in
///   summary.json and in the checkpoint's summary;
/// - the VTK snapshots in snapshots/ (`<k>-<stage>-<step>-discs.vtp`, `...-contacts.vtp`);
/// - the temporaries of writes that a kill interrupted (io::is_temporary, here and in
///   snapshots/).
inline std::set<std::filesystem::path> earlier_run_files(const std::filesystem::path& out) {
  namespace fs = std::filesystem;
  std::set<fs::path> files;
  for (const char* name : {"summary.json", "state.json", "last_good_state.json", "checkpoint.json",
                           "discs.pvd", "contacts.pvd"})
    files.insert(out / name);
  const auto stages_of = [&](const nlohmann::json& summary) {
    if (!summary.is_object() || !summary.contains("stages") || !summary["stages"].is_array())
      return;
    const auto& stages = summary["stages"];
    for (std::size_t k = 0; k < stages.size(); ++k) {
      if (!stages[k].is_object()) continue;
      // (a save stage writes its file, any other stage its time series)
      const auto file = stages[k].value("file", nlohmann::json());
      const auto name = stages[k].value("name", nlohmann::json());
      std::string own;
      if (file.is_string())
        own = file.get<std::string>();
      else if (name.is_string())
        own = std::to_string(k) + "-" + name.get<std::string>() + ".csv";
      if (detail::own_file_name(own)) files.insert(out / own);
    }
  };
  stages_of(detail::record(out / "summary.json"));
  if (const auto ck = detail::record(checkpoint_path(out));
      ck.is_object() && ck.contains("summary"))
    stages_of(ck["summary"]);
  detail::scan(out, files, [](bool top, const std::string& name) {
    return io::is_temporary(name) || (!top && detail::snapshot_name(name));
  });
  return files;
}

/// Removes what an earlier run left in `out` (earlier_run_files), but `keep` (the state the
/// new run starts from, if it lies there), and snapshots/ if that leaves it empty; returns the
/// names removed, relative to `out`.
inline std::vector<std::string> clear_earlier_run(const std::filesystem::path& out,
                                                  const std::filesystem::path& keep = {}) {
  namespace fs = std::filesystem;
  std::error_code ec;
  std::vector<std::string> removed;
  for (const auto& f : earlier_run_files(out))
    if (fs::is_regular_file(f) && !(!keep.empty() && fs::equivalent(f, keep, ec)) && fs::remove(f))
      removed.push_back(f.lexically_relative(out).string());
  if (fs::is_directory(out / "snapshots", ec) && fs::is_empty(out / "snapshots", ec))
    fs::remove(out / "snapshots", ec);
  return removed;
}

/// Removes the temporaries a killed run left in `out` (a resumed run keeps everything else);
/// returns how many.
inline std::size_t remove_temporaries(const std::filesystem::path& out) {
  std::set<std::filesystem::path> temporaries;
  detail::scan(out, temporaries,
               [](bool, const std::string& name) { return io::is_temporary(name); });
  std::size_t n = 0;
  std::error_code ec;
  for (const auto& f : temporaries)
    if (std::filesystem::remove(f, ec)) ++n;
  return n;
}

}  // namespace gdem::protocol
