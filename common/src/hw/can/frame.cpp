#include "teleop/hw/can/frame.hpp"

#include <cstdio>

namespace teleop::hw::can {

Frame make_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  Frame f;
  f.id = id;
  for (std::uint8_t b : bytes) {
    if (f.len == 8) break;
    f.data[f.len++] = b;
  }
  return f;
}

std::string to_candump(const Frame& f) {
  char buf[48];
  std::string s;
  if (f.error) {
    std::snprintf(buf, sizeof buf, "%08X#", static_cast<unsigned>(f.id | 0x20000000u));
  } else if (f.extended) {
    std::snprintf(buf, sizeof buf, "%08X#", static_cast<unsigned>(f.id & 0x1FFFFFFFu));
  } else {
    std::snprintf(buf, sizeof buf, "%03X#", static_cast<unsigned>(f.id & 0x7FFu));
  }
  s = buf;
  if (f.rtr) return s + "R";
  const int n = f.len > 8 ? 8 : f.len;
  for (int i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%02X", f.data[static_cast<std::size_t>(i)]);
    s += buf;
  }
  return s;
}

namespace {
int hexval(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}
}  // namespace

bool parse_candump(std::string_view text, Frame& out) {
  const auto hash = text.find('#');
  if (hash == std::string_view::npos || hash == 0) return false;
  const std::string_view id = text.substr(0, hash);
  if (id.size() != 3 && id.size() != 8) return false;
  std::uint32_t v = 0;
  for (char c : id) {
    const int h = hexval(c);
    if (h < 0) return false;
    v = (v << 4) | static_cast<std::uint32_t>(h);
  }
  Frame f;
  if (id.size() == 8) {
    if (v & 0x20000000u) {
      f.error = true;
      f.id = v & 0x1FFFFFFFu;
    } else {
      f.extended = true;
      f.id = v & 0x1FFFFFFFu;
    }
  } else {
    if (v > 0x7FF) return false;
    f.id = v;
  }
  std::string_view data = text.substr(hash + 1);
  while (!data.empty() && (data.back() == '\n' || data.back() == '\r' || data.back() == ' ')) data.remove_suffix(1);
  if (data == "R" || data == "r") {
    f.rtr = true;
    out = f;
    return true;
  }
  std::size_t i = 0;
  while (i < data.size()) {
    if (data[i] == '.') {  // cansend allows '.' between bytes
      ++i;
      continue;
    }
    if (i + 1 >= data.size() || f.len == 8) return false;
    const int hi = hexval(data[i]), lo = hexval(data[i + 1]);
    if (hi < 0 || lo < 0) return false;
    f.data[f.len++] = static_cast<std::uint8_t>(hi * 16 + lo);
    i += 2;
  }
  out = f;
  return true;
}

}  // namespace teleop::hw::can
