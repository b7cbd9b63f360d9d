// Progress of long work on stderr: on a terminal one line redrawn in place (count, rate, time left),
// otherwise a plain line every few seconds so that logs stay readable; nothing when quiet. One
// reporter for every command; libraries report through a callback (ProgressFn) and never print.
#pragma once

#include <chrono>
#include <cstddef>
#include <functional>
#include <iosfwd>
#include <string>

namespace bimloc::core {

// done of total (total 0: unknown).
using ProgressFn = std::function<void(std::size_t done, std::size_t total)>;

struct ProgressOptions {
  bool quiet = false;
  double redraw_interval_s = 0.2;  // terminal: shortest time between two redraws
  double line_interval_s = 5.0;    // not a terminal: a line this often
  double delay_s = 1.0;            // nothing is shown for work that ends sooner
  std::ostream* out = nullptr;     // default std::cerr
  int terminal = -1;               // -1: ask isatty(stderr); 0 / 1: force (tests)
};

class Progress {
 public:
  Progress(std::string what, std::size_t total, const ProgressOptions& options = {});
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void update(std::size_t done);
  void update(std::size_t done, std::size_t total);
  void add(std::size_t n = 1) { update(done_ + n); }
  // The final line (terminal: the redrawn line completed with a newline). Called by the destructor.
  void finish();
  // A callback for library functions that report through ProgressFn.
  ProgressFn callback();

  // "what: 120/400 (30%), 12.5/s, 0:22 left" as shown; exposed for tests.
  std::string line(double elapsed_s) const;

 private:
  void show(bool final_line);

  std::string what_;
  std::size_t total_ = 0, done_ = 0;
  ProgressOptions options_;
  bool terminal_ = false, shown_ = false, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_;
  std::size_t last_width_ = 0;
};

}  // namespace bimloc::core
