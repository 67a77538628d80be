// Ranges of the settings tables (include/freeform/core/settings_table.hpp).
#include "freeform/core/settings_table.hpp"

#include <cmath>
#include <sstream>

namespace freeform {

namespace {
std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  std::string t = s.str();  // 1e+07 -> 1e7, 1e-05 -> 1e-5
  for (const char* from : {"e+0", "e+", "e-0"}) {
    const size_t at = t.find(from);
    if (at != std::string::npos) t.replace(at, std::string(from).size(), std::string(from) == "e-0" ? "e-" : "e");
  }
  return t;
}
}  // namespace

bool FieldRange::contains(double v) const {
  if (!std::isfinite(v)) return false;
  if (zero_is_auto && v == 0) return true;
  const bool above = lo_open ? v > lo : v >= lo;
  const bool below = hi_open ? v < hi : v <= hi;
  return above && below;
}

std::string FieldRange::describe(bool integer) const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (zero_is_auto && lo == 0 && lo_open && !has_hi) return ">= 0";
  std::string out;
  if (has_lo && has_hi) {
    if (integer && !lo_open && !hi_open) out = "in " + number_text(lo) + ".." + number_text(hi);
    else out = std::string("in ") + (lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) + (hi_open ? ")" : "]");
  } else if (has_lo) {
    out = std::string(lo_open ? "> " : ">= ") + number_text(lo);
  } else if (has_hi) {
    out = std::string(hi_open ? "< " : "<= ") + number_text(hi);
  }
  if (zero_is_auto && !out.empty()) out += " or 0";
  return out;
}

void check_setting(const std::string& key, double value, const FieldRange& range, bool integer, const std::string& doc) {
  if (range.contains(value)) return;
  const std::string allowed = range.describe(integer);
  throw Error(key + " must be " + (allowed.empty() ? std::string("finite") : allowed) +
              (range.zero_is_auto ? " (0: automatic)" : "") + " (got " + number_text(value) + ")" +
              (doc.empty() ? "" : ": " + doc));
}

}  // namespace freeform
