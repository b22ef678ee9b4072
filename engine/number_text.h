// A double as text with 17 significant digits ("%.17g"): the text reads back to the same bits
// (canonical parameter text and run keys, XDMF times, sweep expansion, messages that must
// not round a value into a valid one). The only such formatter of the project.
#pragma once

#include <cstdio>
#include <string>

namespace segwave {

inline std::string text17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace segwave
