// Strict reading of JSON input: every key known, every value checked, errors name the path.
#pragma once

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace gdem::io {

/// An input error: `path` is a JSON path such as `$.stages[2].mu`.
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& path, const std::string& what)
      : std::runtime_error(path + ": " + what), path_(path) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// A view of one JSON object that records which keys were read; `finish()` rejects the
/// others. Numbers are range-checked; wrong types are errors naming path and value.
class JsonObject {
 public:
  JsonObject(const nlohmann::json& j, std::string path) : j_(j), path_(std::move(path)) {
    if (!j_.is_object()) fail(path_, "expected an object, got " + shown(j_));
  }

  const std::string& path() const { return path_; }
  bool has(const std::string& key) const { return j_.contains(key); }
  std::string path_of(const std::string& key) const { return path_ + "." + key; }

  /// A number in [lo, hi] (open at `lo` if lo_open); `fallback` when absent, unless required.
  double number(const std::string& key, double fallback, double lo, double hi,
                bool lo_open = false) {
    if (!has(key)) return fallback;
    return number_required(key, lo, hi, lo_open);
  }
  double number_required(const std::string& key, double lo, double hi, bool lo_open = false) {
    const auto& v = get(key);
    if (!v.is_number()) fail(path_of(key), "expected a number, got " + shown(v));
    const double x = v.get<double>();
    if (lo_open ? !(x > lo) : !(x >= lo))
      fail(path_of(key),
           "must be " + std::string(lo_open ? "> " : ">= ") + num(lo) + ", got " + shown(v));
    if (!(x <= hi)) fail(path_of(key), "must be <= " + num(hi) + ", got " + shown(v));
    return x;
  }
  long long integer(const std::string& key, long long fallback, long long lo, long long hi) {
    if (!has(key)) return fallback;
    const auto& v = get(key);
    // Whole numbers written with an exponent (2e7) count as integers.
    const bool whole_float = v.is_number_float() && std::isfinite(v.get<double>()) &&
                             std::floor(v.get<double>()) == v.get<double>() &&
                             std::abs(v.get<double>()) < 9e18;
    if (!v.is_number_integer() && !whole_float)
      fail(path_of(key), "expected an integer, got " + shown(v));
    const long long x = whole_float ? static_cast<long long>(v.get<double>()) : v.get<long long>();
    if (x < lo || x > hi)
      fail(path_of(key),
           "must lie in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + shown(v));
    return x;
  }
  bool boolean(const std::string& key, bool fallback) {
    if (!has(key)) return fallback;
    const auto& v = get(key);
    if (!v.is_boolean()) fail(path_of(key), "expected true or false, got " + shown(v));
    return v.get<bool>();
  }
  std::string string(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& choices = {}) {
    if (!has(key)) return fallback;
    return string_required(key, choices);
  }
  std::string string_required(const std::string& key,
                              const std::vector<std::string>& choices = {}) {
    const auto& v = get(key);
    if (!v.is_string()) fail(path_of(key), "expected a string, got " + shown(v));
    const auto s = v.get<std::string>();
    if (!choices.empty()) {
      for (const auto& c : choices)
        if (c == s) return s;
      std::string list;
      for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
      fail(path_of(key), "must be one of " + list + ", got " + shown(v));
    }
    return s;
  }
  JsonObject object(const std::string& key) { return JsonObject(get(key), path_of(key)); }
  const nlohmann::json& array(const std::string& key) {
    const auto& v = get(key);
    if (!v.is_array()) fail(path_of(key), "expected an array, got " + shown(v));
    return v;
  }
  /// The raw value, marked as read.
  const nlohmann::json& get(const std::string& key) {
    if (!has(key)) fail(path_of(key), "is required");
    used_.insert(key);
    return j_.at(key);
  }
  /// Rejects keys that were never read: a typo must not be ignored silently.
  void finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!used_.count(it.key()))
        fail(path_of(it.key()), "unknown key (value " + shown(it.value()) + ")");
  }

  [[noreturn]] static void fail(const std::string& path, const std::string& what) {
    throw InputError(path, what);
  }
  static std::string shown(const nlohmann::json& v) {
    std::string s = v.dump();
    return s.size() > 60 ? s.substr(0, 57) + "..." : s;
  }
  /// A number as an error message shows it (inf and nan too).
  static std::string num(double x) {
    std::ostringstream o;
    o << x;
    return o.str();
  }

 private:
  const nlohmann::json& j_;
  std::string path_;
  std::set<std::string> used_;
};

/// Opens an input file for reading: a missing file, or a path that is not a regular file (a
/// directory), is an InputError naming it (`what` says which file it was to be).
inline std::ifstream open_input(const std::string& path, const std::string& what) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
    throw InputError(path, "the " + what + " is not a regular file (a directory?)");
  std::ifstream in(path);
  if (!in) throw InputError(path, "cannot open the " + what);
  return in;
}

/// Parses a JSON file; a missing, unreadable or malformed file is an InputError naming it, and
/// so is an object with a key twice (JSON leaves it open; read last-wins, the first value
/// would be ignored without a word), naming the key's path.
inline nlohmann::json read_json_file(const std::string& path, const std::string& what) {
  std::ifstream in = open_input(path, what);
  // (the path to where the parser is: per open object its keys so far and its present key,
  // per open array its present index)
  struct Level {
    bool object;
    std::set<std::string> keys;
    std::string key;
    std::size_t index = 0;
  };
  std::vector<Level> at;
  const auto where = [&](std::size_t levels) {
    std::string s = "$";
    for (std::size_t k = 0; k < levels; ++k) {
      if (at[k].object) {
        s += '.';
        s += at[k].key;
      } else {
        s += '[';
        s += std::to_string(at[k].index);
        s += ']';
      }
    }
    return s;
  };
  const auto element_done = [&] {
    if (!at.empty() && !at.back().object) ++at.back().index;
  };
  using Event = nlohmann::json::parse_event_t;
  const nlohmann::json::parser_callback_t check = [&](int, Event event, nlohmann::json& value) {
    switch (event) {
      case Event::object_start:
      case Event::array_start:
        at.push_back({event == Event::object_start, {}, {}, 0});
        break;
      case Event::key:
        at.back().key = value.get<std::string>();
        if (!at.back().keys.insert(at.back().key).second)
          throw InputError(path, where(at.size()) + ": the key is given twice");
        break;
      case Event::object_end:
      case Event::array_end:
        at.pop_back();
        element_done();
        break;
      case Event::value:
        element_done();
        break;
    }
    return true;
  };
  try {
    return nlohmann::json::parse(in, check);
  } catch (const InputError&) {
    throw;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, std::string("not valid JSON: ") + e.what());
  } catch (const std::exception& e) {  // (a read error of the stream)
    throw InputError(path, "cannot read the " + what + ": " + e.what());
  }
}

}  // namespace gdem::io
