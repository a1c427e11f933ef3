#include "board/record/json.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace aware::record::json {

std::string number(double v) {
  if (!std::isfinite(v)) return "null";
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::string quoted(const std::string& v) {
  std::string s = "\"";
  for (const char c : v) {
    if (c == '"' || c == '\\') {
      s.push_back('\\');
      s.push_back(c);
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      s += b;
    } else {
      s.push_back(c);
    }
  }
  s.push_back('"');
  return s;
}

void Out::key(const char* k) {
  if (!first_) s_.push_back(',');
  first_ = false;
  s_ += quoted(k);
  s_.push_back(':');
}
Out& Out::num(const char* k, double v) {
  key(k);
  s_ += number(v);
  return *this;
}
Out& Out::integer(const char* k, std::int64_t v) {
  key(k);
  s_ += std::to_string(v);
  return *this;
}
Out& Out::boolean(const char* k, bool v) {
  key(k);
  s_ += v ? "true" : "false";
  return *this;
}
Out& Out::str(const char* k, const std::string& v) {
  key(k);
  s_ += quoted(v);
  return *this;
}
Out& Out::vec3(const char* k, double x, double y, double z) {
  key(k);
  s_ += "{\"x\":" + number(x) + ",\"y\":" + number(y) + ",\"z\":" + number(z) + "}";
  return *this;
}
Out& Out::quat(const char* k, double x, double y, double z, double w) {
  key(k);
  s_ += "{\"x\":" + number(x) + ",\"y\":" + number(y) + ",\"z\":" + number(z) + ",\"w\":" + number(w) + "}";
  return *this;
}
Out& Out::raw(const char* k, const std::string& json) {
  key(k);
  s_ += json;
  return *this;
}
Out& Out::stamp(const char* k, std::int64_t ns) {
  key(k);
  // Floor division: a stamp before the epoch still gives 0 <= nsec < 1e9.
  std::int64_t sec = ns / 1000000000, nsec = ns % 1000000000;
  if (nsec < 0) {
    nsec += 1000000000;
    --sec;
  }
  s_ += "{\"sec\":" + std::to_string(sec) + ",\"nsec\":" + std::to_string(nsec) + "}";
  return *this;
}

namespace {
constexpr char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
int b64_value(char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+') return 62;
  if (c == '/') return 63;
  return -1;
}
}  // namespace

std::string base64(const void* data, std::size_t n) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::string s;
  s.reserve((n + 2) / 3 * 4);
  for (std::size_t i = 0; i < n; i += 3) {
    const std::uint32_t v = (static_cast<std::uint32_t>(p[i]) << 16) | (i + 1 < n ? p[i + 1] << 8 : 0) |
                            (i + 2 < n ? p[i + 2] : 0);
    s.push_back(kB64[(v >> 18) & 63]);
    s.push_back(kB64[(v >> 12) & 63]);
    s.push_back(i + 1 < n ? kB64[(v >> 6) & 63] : '=');
    s.push_back(i + 2 < n ? kB64[v & 63] : '=');
  }
  return s;
}

bool unbase64(const std::string& t, std::string* out) {
  out->clear();
  if (t.size() % 4 != 0) return false;
  out->reserve(t.size() / 4 * 3);
  for (std::size_t i = 0; i < t.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      if (t[i + k] == '=' && i + 4 == t.size() && k >= 2) {
        v[k] = 0;
        ++pad;
      } else if (pad > 0 || (v[k] = b64_value(t[i + k])) < 0) {
        return false;
      }
    }
    const std::uint32_t x = (v[0] << 18) | (v[1] << 12) | (v[2] << 6) | v[3];
    out->push_back(static_cast<char>((x >> 16) & 0xFF));
    if (pad < 2) out->push_back(static_cast<char>((x >> 8) & 0xFF));
    if (pad < 1) out->push_back(static_cast<char>(x & 0xFF));
  }
  return true;
}

double Value::number_or(const char* key, double fallback) const {
  const Value* v = get(key);
  return v != nullptr && v->kind == Kind::kNumber ? v->num : (v != nullptr && v->kind == Kind::kNull ? NAN : fallback);
}

std::int64_t Value::int_or(const char* key, std::int64_t fallback) const {
  const Value* v = get(key);
  if (v == nullptr || v->kind != Kind::kNumber) return fallback;
  errno = 0;
  char* end = nullptr;
  const long long x = std::strtoll(v->text.c_str(), &end, 10);
  return errno == 0 && end != nullptr && *end == '\0' ? x : fallback;
}

bool Value::vec3(const char* key, double out[3]) const {
  const Value* v = get(key);
  if (v == nullptr || v->kind != Kind::kObject) return false;
  const char* names[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    const Value* c = v->get(names[i]);
    if (c == nullptr || (c->kind != Kind::kNumber && c->kind != Kind::kNull)) return false;
    out[i] = c->kind == Kind::kNumber ? c->num : NAN;
  }
  return true;
}

namespace {
constexpr int kMaxDepth = 32;

class Parser {
 public:
  Parser(const char* p, std::size_t n) : p_(p), end_(p + n) {}
  bool value(Value* v, int depth);
  bool at_end() {
    space();
    return p_ == end_;
  }
  std::string error;

 private:
  void space() {
    while (p_ < end_ && (*p_ == ' ' || *p_ == '\n' || *p_ == '\t' || *p_ == '\r')) ++p_;
  }
  bool fail(const char* what) {
    if (error.empty()) error = what;
    return false;
  }
  bool literal(const char* w) {
    const std::size_t n = std::strlen(w);
    if (static_cast<std::size_t>(end_ - p_) < n || std::memcmp(p_, w, n) != 0) return fail("an invalid literal");
    p_ += n;
    return true;
  }
  bool string(std::string* s);
  const char* p_;
  const char* end_;
};

bool Parser::string(std::string* s) {
  if (p_ >= end_ || *p_ != '"') return fail("a string expected");
  ++p_;
  while (p_ < end_ && *p_ != '"') {
    const char* run = p_;  // a run without escapes (a point cloud's base64) goes in at once
    while (p_ < end_ && *p_ != '"' && *p_ != '\\') ++p_;
    s->append(run, p_);
    if (p_ >= end_ || *p_ == '"') break;
    char c = *p_++;
    if (c == '\\') {
      if (p_ >= end_) return fail("an unterminated string");
      c = *p_++;
      switch (c) {
        case 'n': c = '\n'; break;
        case 't': c = '\t'; break;
        case 'r': c = '\r'; break;
        case 'b': c = '\b'; break;
        case 'f': c = '\f'; break;
        case 'u': {
          if (end_ - p_ < 4) return fail("a short \\u escape");
          const std::string hex(p_, 4);
          p_ += 4;
          const unsigned long u = std::strtoul(hex.c_str(), nullptr, 16);
          if (u < 0x80) {
            c = static_cast<char>(u);
          } else {  // UTF-8 of the BMP code point (surrogates are kept as they are)
            if (u >= 0x800) {
              s->push_back(static_cast<char>(0xE0 | (u >> 12)));
              s->push_back(static_cast<char>(0x80 | ((u >> 6) & 0x3F)));
            } else {
              s->push_back(static_cast<char>(0xC0 | (u >> 6)));
            }
            c = static_cast<char>(0x80 | (u & 0x3F));
          }
          break;
        }
        default: break;  // \" \\ \/
      }
    }
    s->push_back(c);
  }
  if (p_ >= end_) return fail("an unterminated string");
  ++p_;
  return true;
}

bool Parser::value(Value* v, int depth) {
  if (depth > kMaxDepth) return fail("nested too deeply");
  space();
  if (p_ >= end_) return fail("a value expected");
  const char c = *p_;
  if (c == '{') {
    v->kind = Value::Kind::kObject;
    ++p_;
    space();
    if (p_ < end_ && *p_ == '}') return ++p_, true;
    while (true) {
      space();
      std::string k;
      if (!string(&k)) return false;
      space();
      if (p_ >= end_ || *p_ != ':') return fail("':' expected");
      ++p_;
      if (!value(&v->fields[k], depth + 1)) return false;
      space();
      if (p_ < end_ && *p_ == ',') {
        ++p_;
        continue;
      }
      if (p_ < end_ && *p_ == '}') return ++p_, true;
      return fail("',' or '}' expected");
    }
  }
  if (c == '[') {
    v->kind = Value::Kind::kArray;
    ++p_;
    space();
    if (p_ < end_ && *p_ == ']') return ++p_, true;
    while (true) {
      v->items.emplace_back();
      if (!value(&v->items.back(), depth + 1)) return false;
      space();
      if (p_ < end_ && *p_ == ',') {
        ++p_;
        continue;
      }
      if (p_ < end_ && *p_ == ']') return ++p_, true;
      return fail("',' or ']' expected");
    }
  }
  if (c == '"') {
    v->kind = Value::Kind::kString;
    return string(&v->text);
  }
  if (c == 't') return v->kind = Value::Kind::kBool, v->b = true, literal("true");
  if (c == 'f') return v->kind = Value::Kind::kBool, v->b = false, literal("false");
  if (c == 'n') return v->kind = Value::Kind::kNull, literal("null");
  const char* start = p_;
  while (p_ < end_ && (std::strchr("+-.eE", *p_) != nullptr || (*p_ >= '0' && *p_ <= '9'))) ++p_;
  if (p_ == start || p_ - start > 40) return fail("a number expected");
  v->kind = Value::Kind::kNumber;
  v->text.assign(start, p_);
  char* e = nullptr;
  v->num = std::strtod(v->text.c_str(), &e);
  if (e == nullptr || *e != '\0') return fail("an invalid number");
  return true;
}
}  // namespace

bool parse(const char* text, std::size_t n, Value* out, std::string* error) {
  *out = Value{};
  Parser p(text, n);
  if (!p.value(out, 0) || !p.at_end()) {
    *error = p.error.empty() ? "trailing characters after the JSON value" : p.error;
    return false;
  }
  return true;
}

}  // namespace aware::record::json
