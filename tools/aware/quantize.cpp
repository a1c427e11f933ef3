// `aware quantize`: float checkpoint (*.f32, from the trainer) to the int8 policy file the flight
// stack loads, calibrated on recorded states (`aware sim --record-states`), with an error report
// and a manifest (FILE.json) beside the output.
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/crc.hpp"
#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/quantize/quantize.hpp"
#include "tools/quantize/states_io.hpp"

namespace aware::tools {
namespace {

const char* kUsage =
    "usage: aware quantize --in CKPT.f32 (--calib STATES ... | --synthetic N) --out POLICY.int8\n"
    "                      [--eval STATES] [--rounding gptq|nearest] [--no-bias-correction]\n"
    "                      [--range-margin K] [--json]\n"
    "  Quantizes a float policy checkpoint (int8 weights per output channel, int16 activations,\n"
    "  TFLite 16x8 conventions) for the flight stack. Calibration states come from recorded flights\n"
    "  (aware sim ... --record-states FILE; --calib may repeat) or, to try the tool, from N synthetic\n"
    "  states. Every fifth calibration state is held out for the error report unless --eval is given.\n"
    "  Writes POLICY.int8 and POLICY.int8.json (manifest: source, calibration, method, errors; the\n"
    "  checkpoint's own CKPT.f32.json, if any, is embedded as \"training\").\n"
    "  --rounding: gptq (default; error compensation through the inputs' Hessian) or nearest.\n"
    "  --range-margin: ReLU ranges = K x the calibration maxima (default 2).\n";

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  if (!f) return "";
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string now_iso() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

std::string jstr(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    o += c;
  }
  return o + "\"";
}

}  // namespace

int cmd_quantize(const std::vector<std::string>& args) {
  std::string in, out, eval_file;
  std::vector<std::string> calib_files;
  double synthetic = 0.0, margin = 2.0;
  bool json = false;
  quantize::QuantizeOptions opt;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else if (a == "--json") {
      json = true;
    } else if (a == "--no-bias-correction") {
      opt.bias_correction = false;
    } else if (!has_value) {
      std::fprintf(stderr, "aware quantize: unknown flag or missing value '%s' (see --help)\n", a.c_str());
      return 2;
    } else if (a == "--in") {
      in = args[++i];
    } else if (a == "--out") {
      out = args[++i];
    } else if (a == "--calib") {
      calib_files.push_back(args[++i]);
    } else if (a == "--eval") {
      eval_file = args[++i];
    } else if (a == "--synthetic") {
      if (!parse_number("aware quantize", "--synthetic", args[++i], 1, 100000, &synthetic)) return 2;
    } else if (a == "--range-margin") {
      if (!parse_number("aware quantize", "--range-margin", args[++i], 1.0, 100.0, &margin)) return 2;
    } else if (a == "--rounding") {
      const std::string& r = args[++i];
      if (r == "gptq") {
        opt.rounding = quantize::WeightRounding::kGptq;
      } else if (r == "nearest") {
        opt.rounding = quantize::WeightRounding::kNearest;
      } else {
        std::fprintf(stderr, "aware quantize: --rounding must be gptq or nearest, got '%s'\n", r.c_str());
        return 2;
      }
    } else {
      std::fprintf(stderr, "aware quantize: unknown flag '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  opt.range_margin = margin;
  if (in.empty() || out.empty() || (calib_files.empty() && synthetic == 0.0)) {
    std::fprintf(stderr, "aware quantize: needs --in, --out and --calib or --synthetic (see --help)\n");
    return 2;
  }
  std::string error;
  auto fp = std::make_unique<tasks::policy::FloatPolicy>();
  tasks::policy::StateEncoding enc;
  if (!quantize::read_float_checkpoint(in, fp.get(), &enc, &error)) {
    std::fprintf(stderr, "aware quantize: %s\n", error.c_str());
    return 2;
  }
  std::vector<tasks::policy::PolicyInput> all, calib, eval;
  for (const auto& f : calib_files) {
    std::vector<tasks::policy::PolicyInput> s;
    if (!quantize::read_states(f, &s, &error)) {
      std::fprintf(stderr, "aware quantize: %s\n", error.c_str());
      return 2;
    }
    all.insert(all.end(), s.begin(), s.end());
  }
  if (synthetic > 0.0) {
    const auto s = quantize::synthetic_states(1, static_cast<int>(synthetic));
    all.insert(all.end(), s.begin(), s.end());
  }
  if (!eval_file.empty()) {
    if (!quantize::read_states(eval_file, &eval, &error)) {
      std::fprintf(stderr, "aware quantize: %s\n", error.c_str());
      return 2;
    }
    calib = all;
  } else {
    for (std::size_t i = 0; i < all.size(); ++i) (i % 5 == 4 ? eval : calib).push_back(all[i]);
    if (eval.empty()) eval = calib;
  }
  auto qp = std::make_unique<tasks::policy::QuantPolicy>();
  std::vector<quantize::LayerReport> layers;
  const auto t0 = std::chrono::steady_clock::now();
  if (!quantize::quantize_policy(*fp, calib, opt, qp.get(), &layers, &error)) {
    std::fprintf(stderr, "aware quantize: %s\n", error.c_str());
    return 2;
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const quantize::ErrorReport rep = quantize::evaluate(*fp, *qp, eval);
  if (!quantize::write_quant_policy(out, *qp, enc, &error)) {
    std::fprintf(stderr, "aware quantize: %s\n", error.c_str());
    return 2;
  }
  // The manifest.
  std::ostringstream m;
  m << "{\n  \"format\": \"AWAREPOL v" << tasks::policy::kPolicyFileVersion << ", int8 weights per output channel, int16 activations (16x8)\",\n"
    << "  \"created\": " << jstr(now_iso()) << ",\n  \"source\": " << jstr(in) << ",\n";
  const std::string training = read_text(in + ".json");
  m << "  \"training\": " << (training.empty() ? std::string("null") : training) << ",\n";
  m << "  \"calibration\": {\"states\": " << calib.size() << ", \"files\": [";
  for (std::size_t i = 0; i < calib_files.size(); ++i) m << (i ? ", " : "") << jstr(calib_files[i]);
  m << "], \"synthetic_states\": " << static_cast<int>(synthetic) << "},\n";
  m << "  \"quantization\": {\"rounding\": \"" << (opt.rounding == quantize::WeightRounding::kGptq ? "gptq" : "nearest")
    << "\", \"bias_correction\": " << (opt.bias_correction ? "true" : "false")
    << ", \"range_margin\": " << opt.range_margin << ", \"seconds\": " << secs << "},\n";
  m << "  \"evaluation\": {\"states\": " << rep.states << ", \"max_abs_err\": " << rep.max_abs_err
    << ", \"p99_abs_err\": " << rep.p99_abs_err << ", \"mean_abs_err\": " << rep.mean_abs_err
    << ", \"max_abs_err_per_action\": [";
  for (int k = 0; k < tasks::policy::kActions; ++k)
    m << (k ? ", " : "") << rep.max_abs_err_per_action[static_cast<std::size_t>(k)];
  m << "]},\n  \"layers\": [";
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const auto& l = layers[i];
    m << (i ? ",\n    " : "\n    ") << "{\"name\": " << jstr(l.name) << ", \"in\": " << l.in << ", \"out\": " << l.out
      << ", \"out_scale\": " << l.out_scale << ", \"pre_rms\": " << l.pre_rms << ", \"pre_rms_err\": " << l.pre_rms_err
      << "}";
  }
  m << "\n  ]\n}\n";
  {
    std::ofstream f(out + ".json");
    f << m.str();
    if (!f) {
      std::fprintf(stderr, "aware quantize: %s.json: write error\n", out.c_str());
      return 2;
    }
  }
  if (json) {
    std::printf("%s", m.str().c_str());
  } else {
    std::printf("quantized %s -> %s (%.1f s, %zu calibration states)\n", in.c_str(), out.c_str(), secs, calib.size());
    std::printf("%-8s %6s %6s %12s %12s %12s\n", "layer", "in", "out", "out_scale", "pre_rms", "pre_rms_err");
    for (const auto& l : layers)
      std::printf("%-8s %6d %6d %12.4g %12.4g %12.4g\n", l.name.c_str(), l.in, l.out, l.out_scale, l.pre_rms,
                  l.pre_rms_err);
    std::printf("actions vs float on %d states: max %.4f  p99 %.4f  mean %.5f  (requirement: max <= 0.02)\n",
                rep.states, rep.max_abs_err, rep.p99_abs_err, rep.mean_abs_err);
    std::printf("manifest: %s.json\n", out.c_str());
  }
  return 0;
}

}  // namespace aware::tools
