// Recorded policy states (`aware sim --record-states FILE`): what the policy task encoded each
// major frame, for calibrating the quantizer and checking it. Format: "AWSTATE1", u32 panorama
// inputs, u32 state inputs, then float32 records (panorama, state) to the end of the file.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "tasks/policy/mlp.hpp"
#include "tasks/policy/policy_file.hpp"

namespace aware::tools::quantize {

class StatesWriter {
 public:
  StatesWriter() = default;
  StatesWriter(const StatesWriter&) = delete;
  StatesWriter& operator=(const StatesWriter&) = delete;
  ~StatesWriter() { close(); }
  bool open(const std::string& path, std::string* error);
  bool append(const tasks::policy::PolicyInput& s);
  void close();
  bool is_open() const { return f_ != nullptr; }
  long written() const { return n_; }

 private:
  std::FILE* f_ = nullptr;
  long n_ = 0;
};

// Policy files through tasks/policy/policy_file (whole-file reads; tools side).
bool read_float_checkpoint(const std::string& path, tasks::policy::FloatPolicy* f, tasks::policy::StateEncoding* enc,
                           std::string* error);
bool write_float_checkpoint(const std::string& path, const tasks::policy::FloatPolicy& f,
                            const tasks::policy::StateEncoding& enc, std::string* error);
bool read_quant_policy(const std::string& path, tasks::policy::QuantPolicy* q, tasks::policy::StateEncoding* enc,
                       std::string* error);
bool write_quant_policy(const std::string& path, const tasks::policy::QuantPolicy& q,
                        const tasks::policy::StateEncoding& enc, std::string* error);

bool read_states(const std::string& path, std::vector<tasks::policy::PolicyInput>* out, std::string* error);
bool write_states(const std::string& path, const std::vector<tasks::policy::PolicyInput>& s, std::string* error);

}  // namespace aware::tools::quantize
