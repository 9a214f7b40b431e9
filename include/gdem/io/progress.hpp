// One updating progress line on stderr for long stages: stage, % done, a measure, steps/s, ETA.
#pragma once

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>

namespace gdem::io {

/// Prints "stage  42.0 %  p/sigma0 = 0.998  1.2e+05 steps/s  ETA 31 s" on stderr, at most
/// every 0.5 s on a terminal (rewriting one line with '\r') and every 10 s otherwise (one
/// line each, for log files). `finish()` ends the line. Steps/s and the ETA count from the
/// first update it is shown (a resumed stage's steps before its checkpoint are not this run's).
class Progress {
 public:
  explicit Progress(std::string stage)
      : stage_(std::move(stage)),
        tty_(::isatty(STDERR_FILENO) == 1),
        start_(clock::now()),
        last_(start_) {}

  /// `done` in [0, 1], or negative when the end is not known in advance (an equilibrium).
  void update(double done, std::size_t steps, const std::string& measure) {
    const auto now = clock::now();
    if (!origin_) {
      origin_ = true;
      start_ = now;
      steps0_ = steps;
      done0_ = done;
    }
    if (now - last_ < std::chrono::milliseconds(tty_ ? 500 : 10000)) return;
    last_ = now;
    const std::string line =
        text(stage_, done, steps, measure, std::chrono::duration<double>(now - start_).count(),
             steps0_, done0_);
    if (tty_)
      std::fprintf(stderr, "\r%s\033[K", line.c_str());  // (the rest of the line erased)
    else
      std::fprintf(stderr, "%s\n", line.c_str());
    printed_ = true;
  }

  /// The line for `steps` and `done` (negative: not known), `wall` seconds after the first
  /// update shown, which was at steps0 and done0: steps/s and the ETA over that span.
  static std::string text(const std::string& stage, double done, std::size_t steps,
                          const std::string& measure, double wall, std::size_t steps0,
                          double done0) {
    const double rate = wall > 0.0 && steps > steps0 ? double(steps - steps0) / wall : 0.0;
    std::string line = stage;
    char buf[160];
    if (done >= 0.0) {
      std::snprintf(buf, sizeof buf, "  %5.1f %%", 100.0 * done);
      line += buf;
    } else {
      std::snprintf(buf, sizeof buf, "  step %zu", steps);
      line += buf;
    }
    line += "  " + measure;
    std::snprintf(buf, sizeof buf, "  %.3g steps/s", rate);
    line += buf;
    if (done > done0 && done < 1.0 && done0 >= 0.0) {
      std::snprintf(buf, sizeof buf, "  ETA %.0f s", wall * (1.0 - done) / (done - done0));
      line += buf;
    }
    return line;
  }

  void finish() {
    if (tty_ && printed_) std::fprintf(stderr, "\n");
    printed_ = false;
  }

 private:
  using clock = std::chrono::steady_clock;
  std::string stage_;
  bool tty_;
  bool printed_ = false;
  clock::time_point start_, last_;
  bool origin_ = false;  // (whether start_, steps0_ and done0_ are the first update's)
  std::size_t steps0_ = 0;
  double done0_ = 0.0;
};

}  // namespace gdem::io
