// `aware bench policy [--json] [--iters N] [--policy F.int8 [--float CKPT.f32]] [--states FILE]`:
// the quantized actor (state in, five actions out: encoder and MLP) timed on every kernel this CPU
// has, the kernels compared bit for bit, and the int8 actions against the float network.
// Without --policy the network is a random Glorot one quantized here (GPTQ, synthetic states).
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "tools/alloc/alloc_counter.hpp"
#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/quantize/quantize.hpp"
#include "tools/quantize/states_io.hpp"

namespace aware::tools {

using namespace tasks::policy;

int bench_policy(const std::vector<std::string>& args) {
  bool json = false;
  double iters = 3000;
  std::string policy_file, float_file, states_file;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--json") {
      json = true;
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "usage: aware bench policy [--json] [--iters N] [--policy F.int8 [--float CKPT.f32]] [--states FILE]\n"
          "  Times the int8 actor (encoder + MLP, one state to five actions) per kernel (scalar, avx2,\n"
          "  avxvnni where the CPU has them), checks the kernels agree bit for bit and measures the\n"
          "  error against the float network. Default network: random Glorot, quantized with GPTQ on\n"
          "  synthetic states; --states: recorded states (aware sim --record-states).\n");
      return 0;
    } else if (i + 1 < args.size() && a == "--iters") {
      if (!parse_number("aware bench policy", "--iters", args[++i], 10, 1e7, &iters)) return 2;
    } else if (i + 1 < args.size() && a == "--policy") {
      policy_file = args[++i];
    } else if (i + 1 < args.size() && a == "--float") {
      float_file = args[++i];
    } else if (i + 1 < args.size() && a == "--states") {
      states_file = args[++i];
    } else {
      std::fprintf(stderr, "aware bench policy: unknown flag or missing value '%s'\n", a.c_str());
      return 2;
    }
  }
  std::string error;
  std::vector<PolicyInput> states, calib;
  if (!states_file.empty()) {
    if (!quantize::read_states(states_file, &states, &error)) {
      std::fprintf(stderr, "aware bench policy: %s\n", error.c_str());
      return 2;
    }
    calib = states;
  } else {
    states = quantize::synthetic_states(2, 500);
    calib = quantize::synthetic_states(1, 200);
  }
  auto fp = std::make_unique<FloatPolicy>();
  auto qp = std::make_unique<QuantPolicy>();
  StateEncoding enc;
  bool have_float = true;
  std::string network = "random-glorot (seed 1, GPTQ on 200 synthetic states)";
  if (!policy_file.empty()) {
    network = policy_file;
    if (!quantize::read_quant_policy(policy_file, qp.get(), &enc, &error)) {
      std::fprintf(stderr, "aware bench policy: %s\n", error.c_str());
      return 2;
    }
    have_float = !float_file.empty() && quantize::read_float_checkpoint(float_file, fp.get(), &enc, &error);
    if (!float_file.empty() && !have_float) {
      std::fprintf(stderr, "aware bench policy: %s\n", error.c_str());
      return 2;
    }
  } else {
    quantize::random_policy(1, fp.get());
    if (!quantize::quantize_policy(*fp, calib, quantize::QuantizeOptions{}, qp.get(), nullptr, &error)) {
      std::fprintf(stderr, "aware bench policy: %s\n", error.c_str());
      return 2;
    }
  }
  // Bit-exactness on every state, every kernel against the scalar reference.
  bool exact = true;
  auto ref = std::make_unique<Int8Policy>(Kernel::kScalar);
  auto other = std::make_unique<Int8Policy>(Kernel::kScalar);
  std::vector<Kernel> kernels;
  for (Kernel k : {Kernel::kScalar, Kernel::kAvx2, Kernel::kAvxVnni})
    if (kernel_available(k)) kernels.push_back(k);
  for (Kernel k : kernels) {
    if (k == Kernel::kScalar) continue;
    other->set_kernel(k);
    for (const auto& s : states) {
      std::array<double, kActions> a{}, b{};
      (void)ref->infer(*qp, s, &a);
      (void)other->infer(*qp, s, &b);
      exact = exact && a == b;
    }
  }
  const quantize::ErrorReport err = have_float ? quantize::evaluate(*fp, *qp, states) : quantize::ErrorReport{};
  // Timing per kernel.
  struct Row {
    Kernel k;
    double p50, p99, max;
  };
  std::vector<Row> rows;
  const bool counting = test::alloc_counting();
  std::uint64_t allocs = 0;
  const auto n = static_cast<std::size_t>(iters);
  for (Kernel k : kernels) {
    other->set_kernel(k);
    std::vector<double> us(n);
    std::array<double, kActions> a{};
    for (std::size_t i = 0; i < 50; ++i) (void)other->infer(*qp, states[i % states.size()], &a);  // warm up
    test::reset_alloc_counts();
    for (std::size_t i = 0; i < n; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      (void)other->infer(*qp, states[i % states.size()], &a);
      us[i] = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    }
    allocs += test::alloc_counts().total;
    rows.push_back({k, percentile(us, 0.5), percentile(us, 0.99), percentile(us, 1.0)});
  }
  const Row& best = rows.back();  // kernels are listed slowest to fastest
  constexpr std::size_t params = (kPanoInputs + 1) * kEncoderOut + (kEncoderOut + kStateInputs + 1) * 256 +
                                  (256 + 1) * 256 + (256 + 1) * 128 + (128 + 1) * kActions;
  if (json) {
    std::printf("{\"params\": %zu, \"kernel\": \"%s\", \"infer_us_p50\": %.2f, \"infer_us_p99\": %.2f, "
                "\"bit_exact_kernels\": %s, \"max_abs_err_vs_float\": ",
                params, to_string(best.k), best.p50, best.p99, exact ? "true" : "false");
    if (have_float) {
      std::printf("%.5f, \"p99_abs_err_vs_float\": %.5f", err.max_abs_err, err.p99_abs_err);
    } else {
      std::printf("null");
    }
    std::printf(", \"states\": %zu, \"iters\": %zu, \"network\": \"%s\", \"heap_allocations\": ", states.size(), n,
                network.c_str());
    if (counting) {
      std::printf("%llu", static_cast<unsigned long long>(allocs));
    } else {
      std::printf("null");
    }
    std::printf(", \"kernels\": {");
    for (std::size_t i = 0; i < rows.size(); ++i)
      std::printf("%s\"%s\": {\"p50_us\": %.2f, \"p99_us\": %.2f, \"max_us\": %.2f}", i ? ", " : "",
                  to_string(rows[i].k), rows[i].p50, rows[i].p99, rows[i].max);
    std::printf("}}\n");
  } else {
    std::printf("policy: %zu parameters, %s; %zu states, %zu timed inferences per kernel\n", params, network.c_str(),
                states.size(), n);
    for (const auto& r : rows)
      std::printf("  %-8s p50 %7.2f us  p99 %7.2f us  max %7.2f us\n", to_string(r.k), r.p50, r.p99, r.max);
    std::printf("  kernels bit-exact: %s; heap allocations while timing: %s\n", exact ? "yes" : "NO",
                counting ? std::to_string(allocs).c_str() : "not counted (sanitizer build)");
    if (have_float)
      std::printf("  int8 vs float actions: max %.4f, p99 %.4f (requirement max <= 0.02)\n", err.max_abs_err,
                  err.p99_abs_err);
    std::printf("  target: p99 <= 50 us on the avx2 path\n");
  }
  return 0;
}

}  // namespace aware::tools
