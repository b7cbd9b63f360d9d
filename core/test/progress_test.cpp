#include "bimloc/core/progress.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>

namespace bimloc::core {
namespace {

ProgressOptions forced(std::ostream& out, int terminal) {
  ProgressOptions o;
  o.out = &out;
  o.terminal = terminal;
  o.delay_s = 0;
  o.redraw_interval_s = 0;
  o.line_interval_s = 0;
  return o;
}

TEST(Progress, LineShowsCountRateAndTimeLeft) {
  std::ostringstream out;
  Progress p("frames", 400, forced(out, 0));
  p.update(100);
  // 100 of 400 in 10 s: 10/s, 300 left → 30 s.
  EXPECT_EQ(p.line(10.0), "frames: 100/400 (25%), 10/s, 0:30 left, 0:10 elapsed");
}

TEST(Progress, TerminalRedrawsOneLineLogsGetLines) {
  std::ostringstream tty, log;
  {
    Progress a("x", 3, forced(tty, 1)), b("x", 3, forced(log, 0));
    for (std::size_t i = 1; i <= 3; ++i) {
      a.update(i);
      b.update(i);
    }
  }
  const std::string t = tty.str(), l = log.str();
  EXPECT_EQ(std::count(t.begin(), t.end(), '\n'), 1) << t;  // one line, redrawn with \r
  EXPECT_EQ(std::count(t.begin(), t.end(), '\r'), 4) << t;
  EXPECT_EQ(std::count(l.begin(), l.end(), '\r'), 0) << l;
  EXPECT_EQ(std::count(l.begin(), l.end(), '\n'), 4) << l;  // three updates and the final count
}

TEST(Progress, QuietAndShortWorkPrintNothing) {
  std::ostringstream out;
  ProgressOptions q = forced(out, 1);
  q.quiet = true;
  {
    Progress p("x", 10, q);
    p.update(5);
  }
  ProgressOptions soon = forced(out, 1);
  soon.delay_s = 3600;
  {
    Progress p("x", 10, soon);
    p.update(10);
  }
  EXPECT_EQ(out.str(), "");
}

}  // namespace
}  // namespace bimloc::core
