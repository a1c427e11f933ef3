// JSON for the recordings' messages: a writer that prints doubles so that they read back to the
// same bits (%.17g), and a small parser for what the writer makes (objects, arrays, numbers,
// strings, booleans, null), bounded in depth. Tools only.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace aware::record::json {

class Out {
 public:
  Out() { s_.push_back('{'); }
  Out& num(const char* key, double v);  // non-finite: null
  Out& integer(const char* key, std::int64_t v);
  Out& boolean(const char* key, bool v);
  Out& str(const char* key, const std::string& v);
  Out& vec3(const char* key, double x, double y, double z);  // {"x":..,"y":..,"z":..}
  Out& quat(const char* key, double x, double y, double z, double w);
  Out& raw(const char* key, const std::string& json);  // an already formatted value
  Out& stamp(const char* key, std::int64_t ns);        // {"sec":..,"nsec":..} as Foxglove's time
  std::string done() {
    s_.push_back('}');
    return std::move(s_);
  }

 private:
  void key(const char* k);
  std::string s_;
  bool first_ = true;
};

std::string number(double v);
std::string quoted(const std::string& v);
std::string base64(const void* data, std::size_t n);
bool unbase64(const std::string& text, std::string* out);

struct Value {
  enum class Kind { kNull, kBool, kNumber, kString, kArray, kObject } kind = Kind::kNull;
  bool b = false;
  double num = 0.0;
  std::string text;  // a string's value, or a number's own digits (exact integers past 2^53)
  std::vector<Value> items;
  std::map<std::string, Value> fields;

  const Value* get(const char* key) const {
    const auto it = fields.find(key);
    return it == fields.end() ? nullptr : &it->second;
  }
  double number_or(const char* key, double fallback) const;
  std::int64_t int_or(const char* key, std::int64_t fallback) const;
  bool vec3(const char* key, double out[3]) const;
};

// False with *error (one line) for anything that is not one JSON value.
bool parse(const char* text, std::size_t n, Value* out, std::string* error);

}  // namespace aware::record::json
