// NMEA 0183 parser: framing, checksum, and the RMC and GGA fields (NMEA 0183 v2.3/4.1).
#include "terraind/hal/nmea.hpp"

#include <charconv>
#include <system_error>

namespace terraind::hal::nmea {
namespace {

/// One comma-separated field inside the sentence buffer.
struct Field {
  const std::uint8_t* p = nullptr;
  std::size_t n = 0;
  [[nodiscard]] bool empty() const { return n == 0; }
  [[nodiscard]] char at(std::size_t i) const { return i < n ? static_cast<char>(p[i]) : '\0'; }
};

/// Enough for every standard sentence (GSV has 20 fields, GSA 18); RMC needs 13, GGA 14.
constexpr std::size_t kMaxFields = 40;

[[nodiscard]] bool is_digit(std::uint8_t c) { return c >= '0' && c <= '9'; }

[[nodiscard]] int hex_value(std::uint8_t c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

/// Unsigned decimal of exactly f.n digits.
[[nodiscard]] bool parse_uint(const std::uint8_t* p, std::size_t n, std::uint32_t& out) {
  if (n == 0 || n > 9) return false;
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_digit(p[i])) return false;
    v = v * 10U + static_cast<std::uint32_t>(p[i] - '0');
  }
  out = v;
  return true;
}

/// A plain decimal number: optional '-', digits, optional '.' and digits. No exponent,
/// no "inf"/"nan" (std::from_chars would take those).
[[nodiscard]] bool parse_decimal(const std::uint8_t* p, std::size_t n, double& out) {
  if (n == 0 || n > 32) return false;
  std::size_t i = (p[0] == '-') ? 1 : 0;
  bool digits = false;
  bool dot = false;
  for (std::size_t k = i; k < n; ++k) {
    if (is_digit(p[k])) {
      digits = true;
    } else if (p[k] == '.' && !dot) {
      dot = true;
    } else {
      return false;
    }
  }
  if (!digits) return false;
  const char* b = reinterpret_cast<const char*>(p);
  double v = 0.0;
  auto [end, ec] = std::from_chars(b, b + n, v, std::chars_format::fixed);
  if (ec != std::errc() || end != b + n) return false;
  out = v;
  return true;
}

[[nodiscard]] bool parse_decimal(const Field& f, double& out) { return parse_decimal(f.p, f.n, out); }

/// "hhmmss" or "hhmmss.s..." (up to 9 fraction digits).
[[nodiscard]] bool parse_time(const Field& f, UtcTime& t) {
  if (f.n < 6) return false;
  std::uint32_t hh = 0, mm = 0, ss = 0;
  if (!parse_uint(f.p, 2, hh) || !parse_uint(f.p + 2, 2, mm) || !parse_uint(f.p + 4, 2, ss)) {
    return false;
  }
  // Second 60 occurs at a leap second.
  if (hh > 23 || mm > 59 || ss > 60) return false;
  std::uint32_t ns = 0;
  if (f.n > 6) {
    if (f.p[6] != '.') return false;
    const std::size_t frac = f.n - 7;
    if (frac > 9) return false;
    std::uint32_t v = 0;
    if (frac > 0 && !parse_uint(f.p + 7, frac, v)) return false;
    for (std::size_t k = frac; k < 9; ++k) v *= 10U;
    ns = v;
  }
  t.present = true;
  t.hour = static_cast<std::uint8_t>(hh);
  t.minute = static_cast<std::uint8_t>(mm);
  t.second = static_cast<std::uint8_t>(ss);
  t.nanosecond = ns;
  return true;
}

/// "ddmmyy"; two-digit years pivot at 1980 (the GPS epoch), as gpsd and most receivers do.
[[nodiscard]] bool parse_date(const Field& f, Rmc& r) {
  std::uint32_t dd = 0, mo = 0, yy = 0;
  if (f.n != 6 || !parse_uint(f.p, 2, dd) || !parse_uint(f.p + 2, 2, mo) ||
      !parse_uint(f.p + 4, 2, yy)) {
    return false;
  }
  if (dd < 1 || dd > 31 || mo < 1 || mo > 12) return false;
  r.has_date = true;
  r.day = static_cast<std::uint8_t>(dd);
  r.month = static_cast<std::uint8_t>(mo);
  r.year = static_cast<std::uint16_t>(yy >= 80 ? 1900 + yy : 2000 + yy);
  return true;
}

/// "ddmm.mmmm" / "dddmm.mmmm" with hemisphere letter: degrees are all digits before the
/// last two integer digits, minutes the rest (read as text, so no rounding of the split).
[[nodiscard]] bool parse_angle(const Field& value, const Field& hemi, char positive, char negative,
                               double max_deg, double& out) {
  std::size_t dot = value.n;
  for (std::size_t i = 0; i < value.n; ++i) {
    if (value.p[i] == '.') {
      dot = i;
      break;
    }
  }
  if (dot < 3 || dot > 5) return false;  // at least one degree digit plus two minute digits
  std::uint32_t deg = 0;
  if (!parse_uint(value.p, dot - 2, deg)) return false;
  double minutes = 0.0;
  if (!parse_decimal(value.p + (dot - 2), value.n - (dot - 2), minutes)) return false;
  if (minutes < 0.0 || minutes >= 60.0) return false;
  double v = static_cast<double>(deg) + minutes / 60.0;
  if (v > max_deg) return false;
  if (hemi.n != 1) return false;
  if (hemi.at(0) == negative) {
    v = -v;
  } else if (hemi.at(0) != positive) {
    return false;
  }
  out = v;
  return true;
}

/// Knots to metres per second: 1 kn = 1852 m / 3600 s.
constexpr double kMpsPerKnot = 1852.0 / 3600.0;

Status malformed(Sentence& out, const char* what) {
  out.error = what;
  return Status::Malformed;
}

Status parse_rmc(const Field* f, std::size_t nf, Sentence& out) {
  // f[0] is the address field; data fields start at f[1].
  if (nf < 10) return malformed(out, "RMC: fewer than 9 data fields");
  Rmc& r = out.rmc;
  if (!f[1].empty() && !parse_time(f[1], r.time)) return malformed(out, "RMC: bad UTC time (field 1)");
  if (f[2].n != 1 || (f[2].at(0) != 'A' && f[2].at(0) != 'V')) {
    return malformed(out, "RMC: status (field 2) is not A or V");
  }
  r.valid = f[2].at(0) == 'A';
  if (!f[3].empty() || !f[5].empty()) {
    if (!parse_angle(f[3], f[4], 'N', 'S', 90.0, r.lat_deg)) {
      return malformed(out, "RMC: bad latitude (fields 3-4)");
    }
    if (!parse_angle(f[5], f[6], 'E', 'W', 180.0, r.lon_deg)) {
      return malformed(out, "RMC: bad longitude (fields 5-6)");
    }
    r.has_position = true;
  }
  if (!f[7].empty()) {
    double kn = 0.0;
    if (!parse_decimal(f[7], kn) || kn < 0.0) return malformed(out, "RMC: bad speed (field 7)");
    r.speed_mps = kn * kMpsPerKnot;
    r.has_speed = true;
  }
  if (!f[8].empty()) {
    if (!parse_decimal(f[8], r.course_deg) || r.course_deg < 0.0 || r.course_deg > 360.0) {
      return malformed(out, "RMC: bad course (field 8)");
    }
    r.has_course = true;
  }
  if (!f[9].empty() && !parse_date(f[9], r)) return malformed(out, "RMC: bad date (field 9)");
  if (nf > 10 && !f[10].empty()) {
    double v = 0.0;
    if (!parse_decimal(f[10], v) || v < 0.0 || v > 180.0) {
      return malformed(out, "RMC: bad magnetic variation (field 10)");
    }
    const char h = nf > 11 ? f[11].at(0) : '\0';
    if (h == 'W') {
      v = -v;
    } else if (h != 'E') {
      return malformed(out, "RMC: magnetic variation without E/W (field 11)");
    }
    r.magvar_deg = v;
    r.has_magvar = true;
  }
  if (nf > 12 && !f[12].empty()) {
    if (f[12].n != 1) return malformed(out, "RMC: bad mode indicator (field 12)");
    r.mode = f[12].at(0);
  }
  return Status::Ok;
}

Status parse_gga(const Field* f, std::size_t nf, Sentence& out) {
  if (nf < 7) return malformed(out, "GGA: fewer than 6 data fields");
  Gga& g = out.gga;
  if (!f[1].empty() && !parse_time(f[1], g.time)) return malformed(out, "GGA: bad UTC time (field 1)");
  if (!f[2].empty() || !f[4].empty()) {
    if (!parse_angle(f[2], f[3], 'N', 'S', 90.0, g.lat_deg)) {
      return malformed(out, "GGA: bad latitude (fields 2-3)");
    }
    if (!parse_angle(f[4], f[5], 'E', 'W', 180.0, g.lon_deg)) {
      return malformed(out, "GGA: bad longitude (fields 4-5)");
    }
    g.has_position = true;
  }
  std::uint32_t q = 0;
  if (f[6].n != 1 || !parse_uint(f[6].p, 1, q)) return malformed(out, "GGA: bad fix quality (field 6)");
  g.quality = static_cast<std::uint8_t>(q);
  if (nf > 7 && !f[7].empty()) {
    std::uint32_t s = 0;
    if (!parse_uint(f[7].p, f[7].n, s) || s > 255) return malformed(out, "GGA: bad satellite count (field 7)");
    g.satellites = static_cast<std::uint8_t>(s);
    g.has_satellites = true;
  }
  if (nf > 8 && !f[8].empty()) {
    if (!parse_decimal(f[8], g.hdop) || g.hdop < 0.0) return malformed(out, "GGA: bad HDOP (field 8)");
    g.has_hdop = true;
  }
  if (nf > 9 && !f[9].empty()) {
    if (!parse_decimal(f[9], g.altitude_msl_m)) return malformed(out, "GGA: bad altitude (field 9)");
    g.has_altitude = true;
  }
  if (nf > 11 && !f[11].empty()) {
    if (!parse_decimal(f[11], g.geoid_separation_m)) {
      return malformed(out, "GGA: bad geoid separation (field 11)");
    }
    g.has_geoid_separation = true;
  }
  return Status::Ok;
}

[[nodiscard]] bool is_address_char(std::uint8_t c) {
  return (c >= 'A' && c <= 'Z') || is_digit(c);
}

}  // namespace

Status parse_sentence(const std::uint8_t* data, std::size_t size, Sentence& out) {
  out = Sentence{};
  if (data == nullptr) return malformed(out, "no data");
  // Trailing CR, LF and NUL padding (as in Velodyne position packets) are not part of it.
  while (size > 0 && (data[size - 1] == '\r' || data[size - 1] == '\n' || data[size - 1] == 0)) {
    --size;
  }
  if (size == 0) return malformed(out, "empty sentence");
  if (size > kMaxSentenceBytes) return malformed(out, "longer than 128 characters");
  if (data[0] != '$' && data[0] != '!') return malformed(out, "does not start with '$' or '!'");

  // Body: bytes after the start character and before '*' (or the end).
  std::size_t body_end = size;
  for (std::size_t i = 1; i < size; ++i) {
    const std::uint8_t c = data[i];
    if (c == '*') {
      body_end = i;
      break;
    }
    if (c < 0x20 || c > 0x7E || c == '$' || c == '!') {
      return malformed(out, "non-printable or reserved character in the sentence");
    }
  }
  if (body_end == size) {
    out.error = "no '*hh' checksum";
    return Status::NoChecksum;
  }
  if (body_end + 3 != size) return malformed(out, "checksum is not two hex digits after '*'");
  const int hi = hex_value(data[body_end + 1]);
  const int lo = hex_value(data[body_end + 2]);
  if (hi < 0 || lo < 0) return malformed(out, "checksum is not two hex digits after '*'");
  // The checksum is the XOR of every byte between the start character and '*'.
  std::uint8_t x = 0;
  for (std::size_t i = 1; i < body_end; ++i) x = static_cast<std::uint8_t>(x ^ data[i]);
  if (x != static_cast<std::uint8_t>(hi * 16 + lo)) {
    out.error = "checksum mismatch";
    return Status::BadChecksum;
  }

  // Split the body into fields.
  std::array<Field, kMaxFields> fields{};
  std::size_t nf = 0;
  bool too_many = false;
  std::size_t start = 1;
  for (std::size_t i = 1; i <= body_end; ++i) {
    if (i == body_end || data[i] == ',') {
      if (nf < kMaxFields) {
        fields[nf] = Field{data + start, i - start};
        ++nf;
      } else {
        too_many = true;
      }
      start = i + 1;
    }
  }

  // Address field: talker (2 characters, or "P" for proprietary) + formatter.
  const Field& addr = fields[0];
  if (addr.n < 2 || addr.n > 9) return malformed(out, "address field is not 2-9 characters");
  for (std::size_t i = 0; i < addr.n; ++i) {
    if (!is_address_char(addr.p[i])) return malformed(out, "address field has a character other than A-Z, 0-9");
  }
  const std::size_t talker_n = addr.p[0] == 'P' ? 1 : 2;
  if (addr.n <= talker_n) return malformed(out, "address field has no formatter");
  for (std::size_t i = 0; i < talker_n; ++i) out.talker[i] = static_cast<char>(addr.p[i]);
  const std::size_t fmt_n = addr.n - talker_n;
  if (fmt_n >= out.formatter.size()) return malformed(out, "formatter longer than 7 characters");
  for (std::size_t i = 0; i < fmt_n; ++i) out.formatter[i] = static_cast<char>(addr.p[talker_n + i]);

  auto is = [&](const char* name) {
    for (std::size_t i = 0; i < out.formatter.size(); ++i) {
      if (out.formatter[i] != name[i]) return false;
      if (name[i] == '\0') return true;
    }
    return false;
  };
  if (talker_n == 2 && is("RMC")) {
    out.kind = Formatter::Rmc;
    if (too_many) return malformed(out, "RMC: more than 40 fields");
    return parse_rmc(fields.data(), nf, out);
  }
  if (talker_n == 2 && is("GGA")) {
    out.kind = Formatter::Gga;
    if (too_many) return malformed(out, "GGA: more than 40 fields");
    return parse_gga(fields.data(), nf, out);
  }
  out.error = "formatter not decoded";
  return Status::Unsupported;
}

void Counters::count(Status s) {
  switch (s) {
    case Status::Ok: ++ok; break;
    case Status::Unsupported: ++unsupported; break;
    case Status::BadChecksum: ++bad_checksum; break;
    case Status::NoChecksum: ++no_checksum; break;
    case Status::Malformed: ++malformed; break;
  }
}

bool LineAssembler::push(std::uint8_t byte) {
  if (complete_) {
    complete_ = false;
    size_ = 0;
    in_line_ = false;
  }
  const bool start = byte == '$' || byte == '!';
  const bool end = byte == '\r' || byte == '\n';
  if (discarding_) {
    if (end) {
      discarding_ = false;
    } else if (start) {
      // A new sentence begins; the overlong one was already counted.
      discarding_ = false;
      in_line_ = true;
      buf_[0] = byte;
      size_ = 1;
    }
    return false;
  }
  if (!in_line_) {
    if (start) {
      in_line_ = true;
      buf_[0] = byte;
      size_ = 1;
    } else if (!end) {
      ++skipped_;
    }
    return false;
  }
  if (end) {
    complete_ = true;
    return true;
  }
  if (start) {
    // A start character inside a line: the previous line was cut short (receivers do this
    // when their output buffer overflows). It is dropped and counted; the new one begins.
    ++cut_;
    buf_[0] = byte;
    size_ = 1;
    return false;
  }
  if (size_ >= buf_.size()) {
    ++overlong_;
    discarding_ = true;
    in_line_ = false;
    size_ = 0;
    return false;
  }
  buf_[size_++] = byte;
  return false;
}

}  // namespace terraind::hal::nmea
