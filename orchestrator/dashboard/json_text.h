// JSON text for the dashboard's messages (the page reads them; summaries themselves are
// printed by orchestrator/core/json_output.h).
#pragma once

#include <cmath>
#include <cstdio>
#include <string>

namespace phevsim::dashboard {

// `s` as a JSON string, quoted and escaped (control characters as \u00XX).
inline std::string json_quote(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
          out += b;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// A number with 9 significant digits (SOC and fuel as trace.csv prints them); NaN
// and infinities, which JSON has not, are null.
inline std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

}  // namespace phevsim::dashboard
