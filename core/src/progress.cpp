#include "bimloc/core/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>

namespace bimloc::core {
namespace {

double seconds(std::chrono::steady_clock::duration d) { return std::chrono::duration<double>(d).count(); }

std::string clock_text(double s) {
  const long t = std::lround(s);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  return buf;
}

}  // namespace

Progress::Progress(std::string what, std::size_t total, const ProgressOptions& options)
    : what_(std::move(what)), total_(total), options_(options) {
  if (!options_.out) options_.out = &std::cerr;
  terminal_ = options_.terminal < 0 ? ::isatty(STDERR_FILENO) == 1 : options_.terminal == 1;
  start_ = last_ = std::chrono::steady_clock::now();
}

Progress::~Progress() { finish(); }

std::string Progress::line(double elapsed_s) const {
  std::string s = what_ + ": " + std::to_string(done_);
  if (total_ > 0) {
    s += "/" + std::to_string(total_);
    char pct[16];
    std::snprintf(pct, sizeof pct, " (%.0f%%)", 100.0 * static_cast<double>(done_) / static_cast<double>(total_));
    s += pct;
  }
  if (elapsed_s > 0 && done_ > 0) {
    const double rate = static_cast<double>(done_) / elapsed_s;
    char r[32];
    std::snprintf(r, sizeof r, rate >= 10 ? ", %.0f/s" : ", %.2f/s", rate);
    s += r;
    if (total_ > done_) s += ", " + clock_text(static_cast<double>(total_ - done_) / rate) + " left";
  }
  s += ", " + clock_text(elapsed_s) + " elapsed";
  return s;
}

void Progress::show(bool final_line) {
  const auto now = std::chrono::steady_clock::now();
  const std::string text = line(seconds(now - start_));
  std::ostream& out = *options_.out;
  if (terminal_) {
    out << '\r' << text;
    if (text.size() < last_width_) out << std::string(last_width_ - text.size(), ' ');
    last_width_ = text.size();
    if (final_line) out << '\n';
  } else {
    out << text << '\n';
  }
  out.flush();
  shown_ = true;
  last_ = now;
}

void Progress::update(std::size_t done, std::size_t total) {
  total_ = total;
  update(done);
}

void Progress::update(std::size_t done) {
  done_ = done;
  if (options_.quiet || finished_) return;
  const auto now = std::chrono::steady_clock::now();
  if (seconds(now - start_) < options_.delay_s) return;
  const double interval = terminal_ ? options_.redraw_interval_s : options_.line_interval_s;
  if (!shown_ || seconds(now - last_) >= interval) show(false);
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  // Work that ended before anything was shown stays silent; otherwise the final count.
  if (!options_.quiet && shown_) show(true);
}

ProgressFn Progress::callback() {
  return [this](std::size_t done, std::size_t total) { update(done, total); };
}

}  // namespace bimloc::core
