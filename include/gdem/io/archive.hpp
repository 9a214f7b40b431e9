// Archives for the dynamic state of a simulation and its policies (their `visit_state`
// members): SaveArchive writes it as JSON, LoadArchive reads it back. Doubles round-trip
// exactly (JSON keeps their shortest exact decimal form), so a state saved and loaded
// continues a run bit for bit: this is what checkpoints are made of.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "gdem/core/types.hpp"
#include "gdem/io/json_reader.hpp"

namespace gdem::io {

/// Visits `x`'s dynamic state under `key` if it has any (a `visit_state` member); a policy
/// without one (a fixed cell, a stateless stepper) has nothing to save.
template <class Ar, class T>
void visit_member(Ar& ar, const char* key, T& x) {
  if constexpr (requires { x.visit_state(ar); }) ar.section(key, x);
}

class SaveArchive {
 public:
  static constexpr bool loading = false;

  void operator()(const char* key, const double& x) { j_[key] = x; }
  void operator()(const char* key, const bool& x) { j_[key] = x; }
  void operator()(const char* key, const std::size_t& x) { j_[key] = x; }
  void operator()(const char* key, const std::uint32_t& x) { j_[key] = x; }
  void operator()(const char* key, const Vec2& v) { j_[key] = {v.x(), v.y()}; }
  void operator()(const char* key, const Mat2& m) {
    j_[key] = {m(0, 0), m(0, 1), m(1, 0), m(1, 1)};
  }
  void operator()(const char* key, const std::vector<double>& v) { j_[key] = v; }
  void operator()(const char* key, const std::vector<std::uint32_t>& v) { j_[key] = v; }
  void operator()(const char* key, const std::vector<Vec2>& v) {
    std::vector<double> flat;
    flat.reserve(2 * v.size());
    for (const auto& x : v) {
      flat.push_back(x.x());
      flat.push_back(x.y());
    }
    j_[key] = flat;
  }
  /// Vectors whose length the state itself decides (a pair list): saved the same way.
  template <class T>
  void resizable(const char* key, const std::vector<T>& v) {
    (*this)(key, v);
  }
  template <class T>
  void section(const char* key, T& x) {
    SaveArchive sub;
    x.visit_state(sub);
    j_[key] = std::move(sub.j_);
  }

  const nlohmann::json& json() const { return j_; }

 private:
  nlohmann::json j_ = nlohmann::json::object();
};

/// Reads what SaveArchive wrote. Every value is checked (type, finite, length: a vector must
/// have the length its destination already has, unless declared `resizable`); an error
/// throws InputError naming the JSON path, and never leaves a half-read vector behind.
class LoadArchive {
 public:
  static constexpr bool loading = true;

  LoadArchive(const nlohmann::json& j, std::string path) : j_(j), path_(std::move(path)) {
    if (!j_.is_object()) throw InputError(path_, "must be an object");
  }

  void operator()(const char* key, double& x) { x = number(at(key), where(key)); }
  void operator()(const char* key, bool& x) {
    const auto& v = at(key);
    if (!v.is_boolean()) throw InputError(where(key), "must be true or false");
    x = v.get<bool>();
  }
  void operator()(const char* key, std::size_t& x) { x = count<std::size_t>(at(key), where(key)); }
  void operator()(const char* key, std::uint32_t& x) {
    x = count<std::uint32_t>(at(key), where(key));
  }
  void operator()(const char* key, Vec2& v) {
    const auto d = numbers(key, 2);
    v = Vec2(d[0], d[1]);
  }
  void operator()(const char* key, Mat2& m) {
    const auto d = numbers(key, 4);
    m << d[0], d[1], d[2], d[3];
  }
  void operator()(const char* key, std::vector<double>& v) { v = numbers(key, v.size()); }
  void operator()(const char* key, std::vector<Vec2>& v) { v = pairs(numbers(key, 2 * v.size())); }
  void operator()(const char* key, std::vector<std::uint32_t>& v) {
    v = counts<std::uint32_t>(key, v.size());
  }
  void resizable(const char* key, std::vector<double>& v) { v = numbers(key, npos); }
  void resizable(const char* key, std::vector<Vec2>& v) {
    const auto d = numbers(key, npos);
    if (d.size() % 2) throw InputError(where(key), "must hold pairs of numbers");
    v = pairs(d);
  }
  void resizable(const char* key, std::vector<std::uint32_t>& v) {
    v = counts<std::uint32_t>(key, npos);
  }
  template <class T>
  void section(const char* key, T& x) {
    LoadArchive sub(at(key), where(key));
    x.visit_state(sub);
  }

  /// Fails, naming `key`, unless `ok` (a check on values read together).
  void require(bool ok, const char* key, const std::string& why) const {
    if (!ok) throw InputError(where(key), why);
  }

 private:
  static constexpr std::size_t npos = std::size_t(-1);

  std::string where(const char* key) const { return path_ + "." + key; }
  const nlohmann::json& at(const char* key) const {
    const auto it = j_.find(key);
    if (it == j_.end()) throw InputError(where(key), "is missing");
    return *it;
  }
  static double number(const nlohmann::json& v, const std::string& path) {
    if (!v.is_number()) throw InputError(path, "must be a number, got " + v.dump());
    const double x = v.get<double>();
    if (!std::isfinite(x)) throw InputError(path, "must be finite");
    return x;
  }
  template <class T>
  static T count(const nlohmann::json& v, const std::string& path) {
    if (!v.is_number_unsigned() || v.get<std::uint64_t>() > std::uint64_t(T(-1)))
      throw InputError(path, "must be a non-negative integer in range, got " + v.dump());
    return T(v.get<std::uint64_t>());
  }
  const nlohmann::json& array(const char* key, std::size_t n) const {
    const auto& v = at(key);
    if (!v.is_array()) throw InputError(where(key), "must be an array");
    if (n != npos && v.size() != n)
      throw InputError(where(key), "must hold " + std::to_string(n) + " values, holds " +
                                       std::to_string(v.size()));
    return v;
  }
  std::vector<double> numbers(const char* key, std::size_t n) const {
    const auto& v = array(key, n);
    std::vector<double> out;
    out.reserve(v.size());
    for (std::size_t k = 0; k < v.size(); ++k)
      out.push_back(number(v[k], where(key) + "[" + std::to_string(k) + "]"));
    return out;
  }
  template <class T>
  std::vector<T> counts(const char* key, std::size_t n) const {
    const auto& v = array(key, n);
    std::vector<T> out;
    out.reserve(v.size());
    for (std::size_t k = 0; k < v.size(); ++k)
      out.push_back(count<T>(v[k], where(key) + "[" + std::to_string(k) + "]"));
    return out;
  }
  static std::vector<Vec2> pairs(const std::vector<double>& d) {
    std::vector<Vec2> out(d.size() / 2);
    for (std::size_t k = 0; k < out.size(); ++k) out[k] = Vec2(d[2 * k], d[2 * k + 1]);
    return out;
  }

  const nlohmann::json& j_;
  std::string path_;
};

}  // namespace gdem::io
