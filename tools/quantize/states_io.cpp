#include "tools/quantize/states_io.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>

namespace aware::tools::quantize {
namespace {
constexpr char kMagic[8] = {'A', 'W', 'S', 'T', 'A', 'T', 'E', '1'};
constexpr std::size_t kRecordBytes = 4u * (tasks::policy::kPanoInputs + tasks::policy::kStateInputs);

bool read_bytes(const std::string& path, std::size_t limit, std::vector<std::uint8_t>* out, std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *error = path + ": cannot open";
    return false;
  }
  out->resize(limit + 1);  // one more than any valid file: a longer file is caught by the decoder
  const std::size_t n = std::fread(out->data(), 1, out->size(), f);
  const bool err = std::ferror(f) != 0;
  std::fclose(f);
  if (err) {
    *error = path + ": read error";
    return false;
  }
  out->resize(n);
  return true;
}

bool write_bytes(const std::string& path, const std::vector<std::uint8_t>& b, std::string* error) {
  // Write to a temporary file and rename: a crash never leaves half a policy under the name.
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    *error = path + ": cannot create";
    return false;
  }
  const bool ok = std::fwrite(b.data(), 1, b.size(), f) == b.size();
  if (std::fclose(f) != 0 || !ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    *error = path + ": write error";
    return false;
  }
  return true;
}

template <typename P>
bool read_policy(const std::string& path, std::size_t size, P* p, tasks::policy::StateEncoding* enc,
                 std::string* error) {
  std::vector<std::uint8_t> b;
  if (!read_bytes(path, size, &b, error)) return false;
  const char* why = "";
  if (tasks::policy::decode_policy(b.data(), b.size(), p, enc, &why) != Status::kOk) {
    *error = path + ": " + why;
    return false;
  }
  return true;
}

template <typename P>
bool write_policy(const std::string& path, std::size_t size, const P& p, const tasks::policy::StateEncoding& enc,
                  std::string* error) {
  std::vector<std::uint8_t> b(size);
  std::size_t n = 0;
  if (tasks::policy::encode_policy(p, enc, b.data(), b.size(), &n) != Status::kOk) {
    *error = path + ": encoding failed";
    return false;
  }
  b.resize(n);
  return write_bytes(path, b, error);
}

}  // namespace

bool read_float_checkpoint(const std::string& path, tasks::policy::FloatPolicy* f, tasks::policy::StateEncoding* enc,
                           std::string* error) {
  return read_policy(path, tasks::policy::kFloatFileBytes, f, enc, error);
}
bool write_float_checkpoint(const std::string& path, const tasks::policy::FloatPolicy& f,
                            const tasks::policy::StateEncoding& enc, std::string* error) {
  return write_policy(path, tasks::policy::kFloatFileBytes, f, enc, error);
}
bool read_quant_policy(const std::string& path, tasks::policy::QuantPolicy* q, tasks::policy::StateEncoding* enc,
                       std::string* error) {
  return read_policy(path, tasks::policy::kQuantFileBytes, q, enc, error);
}
bool write_quant_policy(const std::string& path, const tasks::policy::QuantPolicy& q,
                        const tasks::policy::StateEncoding& enc, std::string* error) {
  return write_policy(path, tasks::policy::kQuantFileBytes, q, enc, error);
}

bool StatesWriter::open(const std::string& path, std::string* error) {
  close();
  f_ = std::fopen(path.c_str(), "wb");
  if (f_ == nullptr) {
    *error = path + ": cannot create the states file";
    return false;
  }
  const std::uint32_t dims[2] = {tasks::policy::kPanoInputs, tasks::policy::kStateInputs};
  if (std::fwrite(kMagic, 1, 8, f_) != 8 || std::fwrite(dims, 4, 2, f_) != 2) {
    *error = path + ": write error";
    close();
    return false;
  }
  return true;
}

bool StatesWriter::append(const tasks::policy::PolicyInput& s) {
  if (f_ == nullptr) return false;
  const bool ok = std::fwrite(s.pano.data(), 4, s.pano.size(), f_) == s.pano.size() &&
                  std::fwrite(s.state.data(), 4, s.state.size(), f_) == s.state.size();
  if (ok) ++n_;
  return ok;
}

void StatesWriter::close() {
  if (f_ != nullptr) std::fclose(f_);
  f_ = nullptr;
}

bool read_states(const std::string& path, std::vector<tasks::policy::PolicyInput>* out, std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *error = path + ": cannot open the states file";
    return false;
  }
  char magic[8];
  std::uint32_t dims[2];
  bool ok = std::fread(magic, 1, 8, f) == 8 && std::memcmp(magic, kMagic, 8) == 0 && std::fread(dims, 4, 2, f) == 2;
  if (!ok) {
    std::fclose(f);
    *error = path + ": not a states file (bad header)";
    return false;
  }
  if (dims[0] != tasks::policy::kPanoInputs || dims[1] != tasks::policy::kStateInputs) {
    std::fclose(f);
    *error = path + ": state dimensions differ from this build";
    return false;
  }
  out->clear();
  std::vector<unsigned char> rec(kRecordBytes);
  for (;;) {
    const std::size_t n = std::fread(rec.data(), 1, kRecordBytes, f);
    if (n == 0) break;
    if (n != kRecordBytes) {
      std::fclose(f);
      *error = path + ": truncated record " + std::to_string(out->size());
      return false;
    }
    tasks::policy::PolicyInput s;
    std::memcpy(s.pano.data(), rec.data(), 4 * s.pano.size());
    std::memcpy(s.state.data(), rec.data() + 4 * s.pano.size(), 4 * s.state.size());
    bool finite = true;
    for (float v : s.pano) finite = finite && std::isfinite(v);
    for (float v : s.state) finite = finite && std::isfinite(v);
    if (!finite) {  // the recorder writes encoded (finite) states: this file was altered
      std::fclose(f);
      *error = path + ": record " + std::to_string(out->size()) + " holds NaN or Inf";
      out->clear();
      return false;
    }
    out->push_back(s);
  }
  std::fclose(f);
  if (out->empty()) {
    *error = path + ": no states in the file";
    return false;
  }
  return true;
}

bool write_states(const std::string& path, const std::vector<tasks::policy::PolicyInput>& s, std::string* error) {
  StatesWriter w;
  if (!w.open(path, error)) return false;
  for (const auto& x : s)
    if (!w.append(x)) {
      *error = path + ": write error";
      return false;
    }
  return true;
}

}  // namespace aware::tools::quantize
