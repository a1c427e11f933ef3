#include "tools/sim/map_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <lzf.h>

namespace aware::sim {
namespace {

bool fail(std::string* error, const std::string& path, const std::string& what) {
  if (error != nullptr) *error = path + ": " + what;
  return false;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool read_whole_file(const std::string& path, std::string* bytes, std::string* error) {
  // Only regular files of bounded size: a FIFO or /dev/zero would never end, a directory has no bytes.
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return fail(error, path, "cannot open file");
  if (!std::filesystem::is_regular_file(path, ec)) return fail(error, path, "not a regular file");
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return fail(error, path, "cannot read its size");
  if (size > kMapFileMaxBytes) {
    return fail(error, path, std::to_string(size) + " bytes, more than the " + std::to_string(kMapFileMaxBytes >> 20) +
                                 " MiB a map may have");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(error, path, "cannot open file");
  bytes->resize(static_cast<std::size_t>(size));
  in.read(bytes->data(), static_cast<std::streamsize>(size));
  if (static_cast<std::uintmax_t>(in.gcount()) != size) return fail(error, path, "read error");
  return true;
}

// Scalar types both formats use; each reads one value at a byte address as double.
enum class Scalar { kI8, kU8, kI16, kU16, kI32, kU32, kF32, kF64, kInvalid };

std::size_t scalar_size(Scalar s) {
  switch (s) {
    case Scalar::kI8: case Scalar::kU8: return 1;
    case Scalar::kI16: case Scalar::kU16: return 2;
    case Scalar::kI32: case Scalar::kU32: case Scalar::kF32: return 4;
    case Scalar::kF64: return 8;
    default: return 0;
  }
}

template <typename T>
double load_as(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return static_cast<double>(v);
}

double read_scalar(Scalar s, const char* p) {
  switch (s) {
    case Scalar::kI8: return load_as<std::int8_t>(p);
    case Scalar::kU8: return load_as<std::uint8_t>(p);
    case Scalar::kI16: return load_as<std::int16_t>(p);
    case Scalar::kU16: return load_as<std::uint16_t>(p);
    case Scalar::kI32: return load_as<std::int32_t>(p);
    case Scalar::kU32: return load_as<std::uint32_t>(p);
    case Scalar::kF32: return load_as<float>(p);
    case Scalar::kF64: return load_as<double>(p);
    default: return 0.0;
  }
}

struct Field {
  std::string name;
  Scalar type = Scalar::kInvalid;
  std::size_t count = 1;
  std::size_t offset = 0;  // byte offset inside one record (binary) or token index (ascii)
};

// Sizes from a header are products of untrusted numbers: each one is checked before it is used.
bool mul(std::size_t a, std::size_t b, std::size_t* r) { return !__builtin_mul_overflow(a, b, r); }
bool add(std::size_t a, std::size_t b, std::size_t* r) { return !__builtin_add_overflow(a, b, r); }

// At most what `bytes` can hold, so a header that claims more points than the file has cannot make
// the loader reserve them.
std::size_t reserve_bound(std::size_t claimed, std::size_t bytes, std::size_t min_record_bytes) {
  return std::min(claimed, bytes / std::max<std::size_t>(min_record_bytes, 1));
}

void push_point(MapCloud* out, double x, double y, double z) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
    ++out->dropped_nonfinite;
    return;
  }
  if (std::fabs(x) > kMapCoordMax_m || std::fabs(y) > kMapCoordMax_m || std::fabs(z) > kMapCoordMax_m) {
    ++out->dropped_far;
    return;
  }
  out->points.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
}

bool parse_size(const std::string& token, std::size_t* value) {
  if (token.empty() || token.size() > 12) return false;
  for (char c : token) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  }
  *value = static_cast<std::size_t>(std::stoull(token));
  return true;
}

// Locates x, y and z among the fields; their indices go to xyz[].
bool find_xyz(const std::vector<Field>& fields, int xyz[3], const std::string& path, std::string* error) {
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    xyz[k] = -1;
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (fields[i].name == names[k]) xyz[k] = static_cast<int>(i);
    }
    if (xyz[k] < 0) return fail(error, path, std::string("no '") + names[k] + "' field");
    if (fields[static_cast<std::size_t>(xyz[k])].count != 1) {
      return fail(error, path, std::string("field '") + names[k] + "' must have count 1");
    }
  }
  return true;
}

// ASCII bodies (PCD and PLY): one record per line, whitespace-separated numbers.
bool parse_ascii_records(const std::string& bytes, std::size_t pos, std::size_t records, std::size_t tokens_per_record,
                         const std::vector<Field>& fields, const int xyz[3], MapCloud* out, const std::string& path,
                         std::string* error) {
  // A record of n numbers takes at least 2n - 1 bytes ("0 0 0"): more tokens than the file could
  // hold is a bad header, refused before the buffer for one record is made.
  if (tokens_per_record == 0 || tokens_per_record > bytes.size() / 2 + 1) {
    return fail(error, path, "a record of " + std::to_string(tokens_per_record) + " values cannot fit in the file");
  }
  std::vector<double> values(tokens_per_record);
  std::size_t line_no = 0;
  std::size_t done = 0;
  while (done < records) {
    if (pos >= bytes.size()) {
      return fail(error, path, "truncated: " + std::to_string(done) + " of " + std::to_string(records) + " points");
    }
    std::size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) end = bytes.size();
    const char* p = bytes.data() + pos;
    const char* line_end = bytes.data() + end;
    pos = end + 1;
    ++line_no;
    // Skip blank lines.
    const char* q = p;
    while (q < line_end && std::isspace(static_cast<unsigned char>(*q))) ++q;
    if (q == line_end) continue;
    std::size_t n = 0;
    while (q < line_end) {
      char* next = nullptr;
      const double v = std::strtod(q, &next);
      if (next == q) {
        return fail(error, path, "data record " + std::to_string(done + 1) + ": not a number");
      }
      if (n < tokens_per_record) values[n] = v;
      ++n;
      q = next;
      while (q < line_end && std::isspace(static_cast<unsigned char>(*q))) ++q;
    }
    if (n != tokens_per_record) {
      return fail(error, path, "data record " + std::to_string(done + 1) + " has " + std::to_string(n) +
                                   " values, the header says " + std::to_string(tokens_per_record));
    }
    push_point(out, values[fields[static_cast<std::size_t>(xyz[0])].offset],
               values[fields[static_cast<std::size_t>(xyz[1])].offset],
               values[fields[static_cast<std::size_t>(xyz[2])].offset]);
    ++done;
  }
  return true;
}

// Binary bodies: records of fixed size, fields at fixed offsets (array of structures).
void parse_binary_records(const char* data, std::size_t records, std::size_t record_size, const std::vector<Field>& fields,
                          const int xyz[3], MapCloud* out) {
  const Field& fx = fields[static_cast<std::size_t>(xyz[0])];
  const Field& fy = fields[static_cast<std::size_t>(xyz[1])];
  const Field& fz = fields[static_cast<std::size_t>(xyz[2])];
  for (std::size_t i = 0; i < records; ++i) {
    const char* r = data + i * record_size;
    push_point(out, read_scalar(fx.type, r + fx.offset), read_scalar(fy.type, r + fy.offset),
               read_scalar(fz.type, r + fz.offset));
  }
}

Scalar pcd_scalar(char type, std::size_t size) {
  if (type == 'F') return size == 4 ? Scalar::kF32 : size == 8 ? Scalar::kF64 : Scalar::kInvalid;
  if (type == 'I') {
    return size == 1 ? Scalar::kI8 : size == 2 ? Scalar::kI16 : size == 4 ? Scalar::kI32 : Scalar::kInvalid;
  }
  if (type == 'U') {
    return size == 1 ? Scalar::kU8 : size == 2 ? Scalar::kU16 : size == 4 ? Scalar::kU32 : Scalar::kInvalid;
  }
  return Scalar::kInvalid;
}

}  // namespace

bool load_pcd(const std::string& path, MapCloud* out, std::string* error) {
  *out = MapCloud{};
  std::string bytes;
  if (!read_whole_file(path, &bytes, error)) return false;
  return parse_pcd(bytes, path, out, error);
}

bool parse_pcd(const std::string& bytes, const std::string& path, MapCloud* out, std::string* error) {
  *out = MapCloud{};

  std::vector<std::string> names, sizes, types, counts;
  std::size_t width = 0, height = 1, points = 0;
  bool have_points = false, have_width = false;
  std::string data;
  std::size_t pos = 0;
  while (data.empty()) {
    if (pos >= bytes.size()) return fail(error, path, "header ends before a DATA line (not a PCD file?)");
    std::size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) end = bytes.size();
    std::string line = bytes.substr(pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    std::vector<std::string> rest;
    for (std::string t; ls >> t;) rest.push_back(t);
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS") names = rest;
    else if (key == "SIZE") sizes = rest;
    else if (key == "TYPE") types = rest;
    else if (key == "COUNT") counts = rest;
    else if (key == "WIDTH") { if (rest.size() != 1 || !parse_size(rest[0], &width)) return fail(error, path, "bad WIDTH"); have_width = true; }
    else if (key == "HEIGHT") { if (rest.size() != 1 || !parse_size(rest[0], &height)) return fail(error, path, "bad HEIGHT"); }
    else if (key == "POINTS") { if (rest.size() != 1 || !parse_size(rest[0], &points)) return fail(error, path, "bad POINTS"); have_points = true; }
    else if (key == "DATA") {
      if (rest.size() != 1) return fail(error, path, "bad DATA line");
      data = rest[0];
    } else {
      return fail(error, path, "unknown header line '" + key + "'");
    }
  }
  if (names.empty()) return fail(error, path, "no FIELDS line");
  if (sizes.size() != names.size() || types.size() != names.size()) {
    return fail(error, path, "FIELDS, SIZE and TYPE disagree in length");
  }
  if (counts.empty()) counts.assign(names.size(), "1");
  if (counts.size() != names.size()) return fail(error, path, "FIELDS and COUNT disagree in length");
  std::size_t wh = 0;
  if (!mul(width, height, &wh)) return fail(error, path, "WIDTH x HEIGHT overflows");
  if (!have_points) {
    if (!have_width) return fail(error, path, "no POINTS or WIDTH line");
    points = wh;
  }
  if (have_width && wh != points) {
    return fail(error, path, "WIDTH x HEIGHT (" + std::to_string(wh) + ") disagrees with POINTS (" +
                                 std::to_string(points) + ")");
  }

  std::vector<Field> fields(names.size());
  std::size_t record_size = 0, tokens = 0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    std::size_t size = 0, count = 0;
    if (!parse_size(sizes[i], &size) || !parse_size(counts[i], &count) || count == 0 || types[i].size() != 1) {
      return fail(error, path, "bad SIZE/TYPE/COUNT for field '" + names[i] + "'");
    }
    fields[i].name = names[i];
    fields[i].type = pcd_scalar(types[i][0], size);
    fields[i].count = count;
    if (fields[i].type == Scalar::kInvalid) {
      return fail(error, path, "unsupported type " + types[i] + std::to_string(size) + " for field '" + names[i] + "'");
    }
    fields[i].offset = data == "ascii" ? tokens : record_size;
    std::size_t field_bytes = 0;
    if (!mul(size, count, &field_bytes) || !add(record_size, field_bytes, &record_size) || !add(tokens, count, &tokens)) {
      return fail(error, path, "field sizes overflow (field '" + names[i] + "', COUNT " + counts[i] + ")");
    }
  }
  int xyz[3];
  if (!find_xyz(fields, xyz, path, error)) return false;
  const std::size_t body = bytes.size() - std::min(pos, bytes.size());
  std::size_t need = 0;
  if (!mul(points, record_size, &need)) return fail(error, path, "POINTS x record size overflows");
  // ascii: a record takes at least two bytes per value; binary: record_size bytes; compressed: its
  // raw size is bounded below by what the compressed block can decode to (checked there).
  out->points.reserve(reserve_bound(points, data == "binary_compressed" ? body * kLzfMaxExpansion : body,
                                    data == "ascii" ? 2 * tokens : record_size));

  if (data == "ascii") {
    if (!parse_ascii_records(bytes, pos, points, tokens, fields, xyz, out, path, error)) {
      out->points.clear();
      return false;
    }
    return true;
  }
  if (data == "binary") {
    if (body < need) {
      return fail(error, path, "truncated binary data: " + std::to_string(body) + " bytes, " + std::to_string(need) +
                                   " expected");
    }
    parse_binary_records(bytes.data() + pos, points, record_size, fields, xyz, out);
    return true;
  }
  if (data == "binary_compressed") {
    // Two little-endian uint32 sizes, then one LZF block holding the fields one after another.
    if (bytes.size() < pos + 8) return fail(error, path, "truncated binary_compressed header");
    std::uint32_t compressed = 0, raw = 0;
    std::memcpy(&compressed, bytes.data() + pos, 4);
    std::memcpy(&raw, bytes.data() + pos + 4, 4);
    if (raw != need) {
      return fail(error, path, "binary_compressed size " + std::to_string(raw) + " disagrees with the header (" +
                                   std::to_string(need) + " bytes)");
    }
    if (bytes.size() - (pos + 8) < compressed) {
      return fail(error, path, "truncated compressed data: " + std::to_string(bytes.size() - pos - 8) + " of " +
                                   std::to_string(compressed) + " bytes");
    }
    if (static_cast<std::uint64_t>(raw) > static_cast<std::uint64_t>(compressed) * kLzfMaxExpansion) {
      return fail(error, path, "binary_compressed claims " + std::to_string(raw) + " bytes from " +
                                   std::to_string(compressed) + " compressed (LZF decodes at most " +
                                   std::to_string(kLzfMaxExpansion) + "x)");
    }
    std::vector<char> soa(raw);
    if (raw > 0) {
      const unsigned int got = lzf_decompress(bytes.data() + pos + 8, compressed, soa.data(), raw);
      if (got != raw) return fail(error, path, "LZF data is corrupt (decoded " + std::to_string(got) + " bytes)");
    }
    // Field k of point i lives at (start of field k) + i * size_k * count_k.
    std::vector<std::size_t> start(fields.size());
    std::size_t acc = 0;
    for (std::size_t k = 0; k < fields.size(); ++k) {
      start[k] = acc;
      acc += points * scalar_size(fields[k].type) * fields[k].count;
    }
    for (std::size_t i = 0; i < points; ++i) {
      double v[3];
      for (int a = 0; a < 3; ++a) {
        const std::size_t k = static_cast<std::size_t>(xyz[a]);
        v[a] = read_scalar(fields[k].type, soa.data() + start[k] + i * scalar_size(fields[k].type));
      }
      push_point(out, v[0], v[1], v[2]);
    }
    return true;
  }
  return fail(error, path, "unsupported DATA encoding '" + data + "'");
}

namespace {

Scalar ply_scalar(const std::string& t) {
  if (t == "char" || t == "int8") return Scalar::kI8;
  if (t == "uchar" || t == "uint8") return Scalar::kU8;
  if (t == "short" || t == "int16") return Scalar::kI16;
  if (t == "ushort" || t == "uint16") return Scalar::kU16;
  if (t == "int" || t == "int32") return Scalar::kI32;
  if (t == "uint" || t == "uint32") return Scalar::kU32;
  if (t == "float" || t == "float32") return Scalar::kF32;
  if (t == "double" || t == "float64") return Scalar::kF64;
  return Scalar::kInvalid;
}

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<Field> props;
  bool has_list = false;
  std::size_t record_size = 0;
};

}  // namespace

bool load_ply(const std::string& path, MapCloud* out, std::string* error) {
  *out = MapCloud{};
  std::string bytes;
  if (!read_whole_file(path, &bytes, error)) return false;
  return parse_ply(bytes, path, out, error);
}

bool parse_ply(const std::string& bytes, const std::string& path, MapCloud* out, std::string* error) {
  *out = MapCloud{};
  std::size_t pos = 0;
  std::string format;
  std::vector<PlyElement> elements;
  bool first = true, ended = false;
  while (!ended) {
    if (pos >= bytes.size()) return fail(error, path, "header has no end_header line");
    std::size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) end = bytes.size();
    std::string line = bytes.substr(pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (first) {
      if (line != "ply") return fail(error, path, "not a PLY file (first line is not 'ply')");
      first = false;
      continue;
    }
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "comment" || key == "obj_info" || key.empty()) continue;
    if (key == "format") {
      std::string version;
      ls >> format >> version;
    } else if (key == "element") {
      PlyElement e;
      std::string count;
      ls >> e.name >> count;
      if (!parse_size(count, &e.count)) return fail(error, path, "bad count for element '" + e.name + "'");
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) return fail(error, path, "property before any element");
      PlyElement& e = elements.back();
      std::string type;
      ls >> type;
      Field f;
      if (type == "list") {
        std::string count_type, item_type;
        ls >> count_type >> item_type >> f.name;
        e.has_list = true;
        e.props.push_back(f);
        continue;
      }
      ls >> f.name;
      f.type = ply_scalar(type);
      if (f.type == Scalar::kInvalid) return fail(error, path, "unsupported property type '" + type + "'");
      f.offset = e.record_size;
      e.record_size += scalar_size(f.type);
      e.props.push_back(f);
    } else if (key == "end_header") {
      ended = true;
    } else {
      return fail(error, path, "unknown header line '" + key + "'");
    }
  }
  const bool ascii = format == "ascii";
  if (!ascii && format != "binary_little_endian") {
    return fail(error, path, "unsupported PLY format '" + format + "' (ascii and binary_little_endian are read)");
  }
  // Elements before the vertices must have fixed-size records so they can be skipped.
  std::size_t skip_bytes = 0, skip_lines = 0;
  const PlyElement* vertex = nullptr;
  for (const PlyElement& e : elements) {
    if (e.name == "vertex") {
      vertex = &e;
      break;
    }
    if (e.count > 0 && e.has_list && !ascii) {
      return fail(error, path, "unsupported: list element '" + e.name + "' before the vertices");
    }
    std::size_t element_bytes = 0;
    if (!mul(e.count, e.record_size, &element_bytes) || !add(skip_bytes, element_bytes, &skip_bytes)) {
      return fail(error, path, "element '" + e.name + "' sizes overflow");
    }
    skip_lines += e.count;
  }
  if (vertex == nullptr) return fail(error, path, "no vertex element");
  if (vertex->has_list) return fail(error, path, "unsupported: list property in the vertex element");
  int xyz[3];
  if (!find_xyz(vertex->props, xyz, path, error)) return false;
  const std::size_t body = bytes.size() - std::min(pos, bytes.size());
  out->points.reserve(reserve_bound(vertex->count, body, ascii ? 2 * vertex->props.size() : vertex->record_size));
  if (ascii) {
    for (std::size_t i = 0; i < skip_lines; ++i) {
      const std::size_t end = bytes.find('\n', pos);
      if (end == std::string::npos) return fail(error, path, "truncated before the vertices");
      pos = end + 1;
    }
    std::vector<Field> props = vertex->props;
    for (std::size_t i = 0; i < props.size(); ++i) props[i].offset = i;
    if (!parse_ascii_records(bytes, pos, vertex->count, props.size(), props, xyz, out, path, error)) {
      out->points.clear();
      return false;
    }
    return true;
  }
  std::size_t need = 0;
  if (!mul(vertex->count, vertex->record_size, &need)) return fail(error, path, "vertex count x record size overflows");
  if (skip_bytes > body || body - skip_bytes < need) {
    return fail(error, path, "truncated binary data: " + std::to_string(skip_bytes > body ? 0 : body - skip_bytes) +
                                 " bytes, " + std::to_string(need) + " expected");
  }
  pos += skip_bytes;
  parse_binary_records(bytes.data() + pos, vertex->count, vertex->record_size, vertex->props, xyz, out);
  return true;
}

bool load_map(const std::string& path, MapCloud* out, std::string* error) {
  const std::string l = lower(path);
  auto ends_with = [&](const char* s) {
    const std::size_t n = std::strlen(s);
    return l.size() >= n && l.compare(l.size() - n, n, s) == 0;
  };
  const bool pcd = ends_with(".pcd");
  if (!pcd && !ends_with(".ply")) {
    out->points.clear();
    return fail(error, path, "unknown map format (expected .pcd or .ply)");
  }
  if (!(pcd ? load_pcd(path, out, error) : load_ply(path, out, error))) return false;
  if (out->points.empty()) {
    return fail(error, path, "no usable point (" + std::to_string(out->dropped_nonfinite) + " non-finite, " +
                                 std::to_string(out->dropped_far) + " beyond 1e6 m)");
  }
  return true;
}

bool write_pcd(const std::string& path, const Points& points, PcdEncoding encoding, std::string* error) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return fail(error, path, "cannot create file");
  const char* data = encoding == PcdEncoding::kAscii ? "ascii" : encoding == PcdEncoding::kBinary ? "binary" : "binary_compressed";
  f << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
    << "WIDTH " << points.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << points.size() << "\nDATA " << data
    << "\n";
  if (encoding == PcdEncoding::kAscii) {
    f.precision(9);
    for (const auto& p : points) f << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  } else if (encoding == PcdEncoding::kBinary) {
    f.write(reinterpret_cast<const char*>(points.data()), static_cast<std::streamsize>(points.size() * 12));
  } else {
    std::vector<float> soa(points.size() * 3);
    for (std::size_t i = 0; i < points.size(); ++i) {
      for (int a = 0; a < 3; ++a) soa[static_cast<std::size_t>(a) * points.size() + i] = points[i][a];
    }
    const auto raw = static_cast<std::uint32_t>(soa.size() * 4);
    std::vector<char> packed(raw + raw / 16 + 64);
    std::uint32_t compressed = raw == 0 ? 0 : lzf_compress(soa.data(), raw, packed.data(), static_cast<unsigned>(packed.size()));
    if (raw > 0 && compressed == 0) return fail(error, path, "LZF compression failed");
    f.write(reinterpret_cast<const char*>(&compressed), 4);
    f.write(reinterpret_cast<const char*>(&raw), 4);
    f.write(packed.data(), compressed);
  }
  if (!f) return fail(error, path, "write failed");
  return true;
}

bool write_ply(const std::string& path, const Points& points, PlyEncoding encoding, std::string* error) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return fail(error, path, "cannot create file");
  f << "ply\nformat " << (encoding == PlyEncoding::kAscii ? "ascii" : "binary_little_endian") << " 1.0\n"
    << "comment written by aware-rt\nelement vertex " << points.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  if (encoding == PlyEncoding::kAscii) {
    f.precision(9);
    for (const auto& p : points) f << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  } else {
    f.write(reinterpret_cast<const char*>(points.data()), static_cast<std::streamsize>(points.size() * 12));
  }
  if (!f) return fail(error, path, "write failed");
  return true;
}

}  // namespace aware::sim
