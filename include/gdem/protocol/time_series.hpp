// One row of a stage's time series, sampled from a simulation, and the CSV that holds them.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "gdem/io/atomic_file.hpp"
#include "gdem/io/json_reader.hpp"
#include "gdem/measure/coordination.hpp"
#include "gdem/measure/energy.hpp"
#include "gdem/measure/stress.hpp"
#include "gdem/measure/unbalanced_force.hpp"
#include "gdem/measure/void_ratio.hpp"

namespace gdem::protocol {

/// What is recorded of a state: stresses (compression positive), tau / sigma_n with
/// tau = -(sigma_xy + sigma_yx) / 2, e, eps_v = -(A - A_ref) / A_ref (positive in
/// compression), contacts, Z, Z*, x0, kinetic energy, unbalanced-force ratio.
struct Row {
  std::size_t step = 0;
  double time = 0, gamma = 0, sxx = 0, syy = 0, sxy = 0, pressure = 0, tau_over_sigma_n = 0;
  double void_ratio = 0, eps_v = 0;
  std::size_t contacts = 0;
  double z = 0, z_star = 0, rattler_fraction = 0, kinetic_energy = 0, unbalanced = 0;
};

template <class Sim>
Row sample(const Sim& sim, std::size_t step, double time, double gamma, double area_ref,
           double sigma_n) {
  Row r;
  r.step = step;
  r.time = time;
  r.gamma = gamma;
  const Mat2 s = sim.stress();
  r.sxx = s(0, 0);
  r.syy = s(1, 1);
  r.sxy = 0.5 * (s(0, 1) + s(1, 0));
  r.pressure = measure::pressure(s);
  r.tau_over_sigma_n = measure::simple_shear_stress(s) / sigma_n;
  const double a = sim.cell().area();
  r.void_ratio = measure::void_ratio(sim.particles().radius, a);
  r.eps_v = (area_ref - a) / area_ref;
  const auto c = measure::coordination(sim);
  r.contacts = c.contacts;
  r.z = c.z;
  r.z_star = c.z_star;
  r.rattler_fraction = c.rattler_fraction;
  r.kinetic_energy = measure::kinetic_energy(sim.particles());
  r.unbalanced = measure::unbalanced_force_ratio(sim);
  return r;
}

/// Rows of one stage, written as CSV at the end of the stage.
class TimeSeries {
 public:
  void add(const Row& r) {
    char buf[512];
    std::snprintf(
        buf, sizeof buf,
        "%zu,%.10g,%.8g,%.10g,%.10g,%.10g,%.10g,%.8g,%.10g,%.8g,%zu,%.6g,%.6g,%.6g,%.6g,%.6g\n",
        r.step, r.time, r.gamma, r.sxx, r.syy, r.sxy, r.pressure, r.tau_over_sigma_n, r.void_ratio,
        r.eps_v, r.contacts, r.z, r.z_star, r.rattler_fraction, r.kinetic_energy, r.unbalanced);
    body_ += buf;
    last_ = r;
    ++rows_;
  }
  std::size_t rows() const { return rows_; }

  /// The rows so far, for a checkpoint, and back (`where` names the JSON path in errors).
  nlohmann::json to_json() const {
    const Row& r = last_;
    return {{"csv", body_},
            {"rows", rows_},
            {"last",
             {r.step, r.time, r.gamma, r.sxx, r.syy, r.sxy, r.pressure, r.tau_over_sigma_n,
              r.void_ratio, r.eps_v, r.contacts, r.z, r.z_star, r.rattler_fraction,
              r.kinetic_energy, r.unbalanced}}};
  }
  static TimeSeries from_json(const nlohmann::json& j, const std::string& where) {
    TimeSeries ts;
    try {
      ts.body_ = j.at("csv").get<std::string>();
      ts.rows_ = j.at("rows").get<std::size_t>();
      check_rows(ts.body_, ts.rows_);
      const auto& l = j.at("last");
      if (!l.is_array() || l.size() != 16) throw std::runtime_error("16 values in \"last\"");
      Row& r = ts.last_;
      r.step = l[0].get<std::size_t>();
      double* d[] = {
          &r.time,       &r.gamma, &r.sxx, &r.syy, &r.sxy, &r.pressure, &r.tau_over_sigma_n,
          &r.void_ratio, &r.eps_v};
      for (std::size_t k = 0; k < 9; ++k) *d[k] = l[k + 1].get<double>();
      r.contacts = l[10].get<std::size_t>();
      double* e[] = {&r.z, &r.z_star, &r.rattler_fraction, &r.kinetic_energy, &r.unbalanced};
      for (std::size_t k = 0; k < 5; ++k) *e[k] = l[k + 11].get<double>();
    } catch (const std::exception& e) {
      throw io::InputError(where, std::string("not a time series: ") + e.what());
    }
    return ts;
  }
  const Row& last() const { return last_; }
  /// That `csv` is `rows` lines of `add`'s 16 numbers (a checkpoint's rows go into the
  /// stage's CSV as they are).
  static void check_rows(const std::string& csv, std::size_t rows) {
    std::size_t lines = 0;
    for (std::size_t at = 0; at < csv.size(); ++lines) {
      const std::size_t end = csv.find('\n', at);
      if (end == std::string::npos) throw std::runtime_error("\"csv\" does not end its last row");
      std::size_t fields = 0;
      for (std::size_t f = at; f <= end; ++fields) {
        const std::size_t stop = std::min(csv.find(',', f), end);
        const std::string field = csv.substr(f, stop - f);
        char* rest = nullptr;
        if (field.empty() || field.find_first_of(" \t") != std::string::npos ||
            (std::strtod(field.c_str(), &rest), *rest != '\0'))
          throw std::runtime_error("row " + std::to_string(lines + 1) + " of \"csv\" has '" +
                                   field.substr(0, 40) + "' where a number belongs");
        f = stop + 1;
      }
      if (fields != 16)
        throw std::runtime_error("row " + std::to_string(lines + 1) + " of \"csv\" has " +
                                 std::to_string(fields) + " values, not 16");
      at = end + 1;
    }
    if (lines != rows)
      throw std::runtime_error("\"csv\" has " + std::to_string(lines) +
                               " rows where \"rows\" says " + std::to_string(rows));
  }
  void write(const std::filesystem::path& path) const {
    io::write_atomically(path,
                         "step,time,gamma,sigma_xx,sigma_yy,sigma_xy,pressure,tau_over_sigma_n,"
                         "void_ratio,eps_v,contacts,z,z_star,rattler_fraction,kinetic_energy,"
                         "unbalanced_force\n" +
                             body_);
  }

 private:
  std::string body_;
  Row last_;
  std::size_t rows_ = 0;
};

/// The measures every stage summary reports, from its last row.
inline nlohmann::json summary_measures(const Row& r) {
  return {{"void_ratio", r.void_ratio},
          {"contacts", r.contacts},
          {"rattler_fraction", r.rattler_fraction},
          {"coordination", r.z_star},
          {"coordination_all", r.z},
          {"pressure", r.pressure},
          {"kinetic_energy", r.kinetic_energy},
          {"unbalanced_force", r.unbalanced}};
}

}  // namespace gdem::protocol
