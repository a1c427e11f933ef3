// The policy file, the state encoding and the policy task: round trips, every kind of bad file
// rejected with the static weights kept, the state laid out as the paper's s_int / s_ext.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "core/crc.hpp"
#include "tasks/mpc/mpc.hpp"
#include "tasks/policy/policy.hpp"
#include "tools/quantize/quantize.hpp"

using namespace aware;
using namespace aware::tasks;
using namespace aware::tasks::policy;
namespace q = aware::tools::quantize;

namespace {
struct Fixture {
  std::unique_ptr<FloatPolicy> fp = std::make_unique<FloatPolicy>();
  std::unique_ptr<QuantPolicy> qp = std::make_unique<QuantPolicy>();
  StateEncoding enc{.pano_range_max_m = 15.0f};
  std::vector<std::uint8_t> file;
  Fixture() {
    q::random_policy(3, fp.get());
    std::string err;
    REQUIRE(q::quantize_policy(*fp, q::synthetic_states(3, 30), {.rounding = q::WeightRounding::kNearest}, qp.get(),
                               nullptr, &err));
    file.resize(kQuantFileBytes);
    std::size_t n = 0;
    REQUIRE(encode_policy(*qp, enc, file.data(), file.size(), &n) == Status::kOk);
    REQUIRE(n == kQuantFileBytes);
  }
};

void fix_crc(std::vector<std::uint8_t>* f) {
  const std::uint32_t c = crc32(f->data(), f->size() - 4);
  std::memcpy(f->data() + f->size() - 4, &c, 4);
}

PolicyObservation observation(const std::vector<float>& pano) {
  PolicyObservation o;
  o.p_world_m = Vec3(1, 2, 3);
  o.v_world_m_s = Vec3(1.0, 0.0, 0.0);
  o.a_world_m_s2 = Vec3(0.0, 2.0, 0.0);
  o.yaw_rad = kPi / 2;
  o.yaw_rate_rad_s = 4.0;
  o.pilot_vel_world_m_s = Vec3(1.0, 0.0, 0.0);
  for (int i = 0; i < kCobsInputs; ++i) o.c_obs[static_cast<std::size_t>(i)] = 100.0 * std::pow(10.0, 0.1 * i);
  o.c_obs_valid = true;
  for (int i = 0; i < kCobsInputs; ++i) o.unknown_cobs[static_cast<std::size_t>(i)] = 0.1 * i;
  o.best_yaw_body_rad = -kPi / 2;
  o.j_best = 10.0;  // one decade below the current heading's 100
  o.information_known = true;
  o.position_info_min = 1000.0;
  o.pano_low_range_m = pano.data();
  return o;
}

// The file's bytes at `at` replaced by `v` (checksum fixed).
template <typename T>
std::vector<std::uint8_t> with_value(const std::vector<std::uint8_t>& file, std::size_t at, T v) {
  auto f = file;
  std::memcpy(f.data() + at, &v, sizeof(T));
  fix_crc(&f);
  return f;
}
}  // namespace

TEST_CASE("the policy file round-trips bit for bit", "[policy]") {
  Fixture fx;
  auto back = std::make_unique<QuantPolicy>();
  StateEncoding enc{};
  const char* why = "";
  REQUIRE(decode_policy(fx.file.data(), fx.file.size(), back.get(), &enc, &why) == Status::kOk);
  CHECK(enc.pano_range_max_m == 15.0f);
  CHECK(back->enc.w == fx.qp->enc.w);
  CHECK(back->l2.bias == fx.qp->l2.bias);
  CHECK(back->out.m0 == fx.qp->out.m0);
  CHECK(back->l1.row_sum == fx.qp->l1.row_sum);
  static Int8Policy a, b;
  for (const auto& s : q::synthetic_states(4, 5)) {
    std::array<double, kActions> x{}, y{};
    a.infer(*fx.qp, s, &x);
    b.infer(*back, s, &y);
    CHECK(x == y);
  }
  // Float checkpoints too.
  std::vector<std::uint8_t> f(kFloatFileBytes);
  std::size_t n = 0;
  REQUIRE(encode_policy(*fx.fp, fx.enc, f.data(), f.size(), &n) == Status::kOk);
  auto fback = std::make_unique<FloatPolicy>();
  REQUIRE(decode_policy(f.data(), n, fback.get(), &enc, &why) == Status::kOk);
  CHECK(fback->l3.w == fx.fp->l3.w);
  // A float checkpoint is not a flight policy, and the other way round.
  CHECK(decode_policy(f.data(), n, back.get(), &enc, &why) == Status::kInvalidArgument);
  CHECK(decode_policy(fx.file.data(), fx.file.size(), fback.get(), &enc, &why) == Status::kInvalidArgument);
}

TEST_CASE("corrupt, truncated and mismatched policy files are rejected", "[policy][fault]") {
  Fixture fx;
  auto out = std::make_unique<QuantPolicy>();
  StateEncoding enc{};
  const char* why = "";
  // A flipped bit anywhere: the checksum (or the magic) catches it.
  for (std::size_t at : {std::size_t{0}, std::size_t{13}, std::size_t{100}, fx.file.size() / 2, fx.file.size() - 1}) {
    auto f = fx.file;
    f[at] ^= 0x10;
    CHECK(decode_policy(f.data(), f.size(), out.get(), &enc, &why) == Status::kCorrupt);
  }
  // Truncated, empty, longer.
  CHECK(decode_policy(fx.file.data(), fx.file.size() - 1, out.get(), &enc, &why) == Status::kCorrupt);
  CHECK(decode_policy(fx.file.data(), 10, out.get(), &enc, &why) == Status::kCorrupt);
  CHECK(decode_policy(fx.file.data(), 0, out.get(), &enc, &why) == Status::kCorrupt);
  // Valid checksum but another version or another network shape. Version 1 (20 state inputs,
  // linear actions) is named.
  auto v1 = with_value<std::uint16_t>(fx.file, 8, 1);
  CHECK(decode_policy(v1.data(), v1.size(), out.get(), &enc, &why) == Status::kInvalidArgument);
  CHECK(std::strstr(why, "version 1") != nullptr);
  auto v3 = with_value<std::uint16_t>(fx.file, 8, 3);
  CHECK(decode_policy(v3.data(), v3.size(), out.get(), &enc, &why) == Status::kInvalidArgument);
  CHECK(std::strstr(why, "unsupported") != nullptr);
  auto shape = fx.file;
  shape[20] = 0x41;  // the encoder's input count
  fix_crc(&shape);
  CHECK(decode_policy(shape.data(), shape.size(), out.get(), &enc, &why) == Status::kInvalidArgument);
  CHECK(std::strstr(why, "shape") != nullptr);
  // A zero scale with a valid checksum.
  auto zero = fx.file;
  const std::size_t first_scale = tasks::policy::detail::kHeaderBytes;  // encoder in_scale
  std::memset(zero.data() + first_scale, 0, 4);
  fix_crc(&zero);
  CHECK(decode_policy(zero.data(), zero.size(), out.get(), &enc, &why) == Status::kCorrupt);
  // Absurd but finite values with a valid checksum: a scale of 1e30, a state scale of 1e-30, an int8
  // input zero point of 1000. Each is refused with a reason.
  const auto with_float = [&](std::size_t at, float v) {
    auto f = fx.file;
    std::memcpy(f.data() + at, &v, 4);
    fix_crc(&f);
    return f;
  };
  auto huge = with_float(first_scale, 1e30f);
  CHECK(decode_policy(huge.data(), huge.size(), out.get(), &enc, &why) == Status::kCorrupt);
  CHECK(std::strstr(why, "out of range") != nullptr);
  const std::size_t action_at = first_scale - (2 * 5 * 8 + 4);  // ActionMap: before the layers
  const std::size_t encoding_at = action_at - 8 * 4;             // StateEncoding: 8 floats before it
  auto tiny = with_float(encoding_at + 8, 1e-30f);               // dp_scale_m
  CHECK(decode_policy(tiny.data(), tiny.size(), out.get(), &enc, &why) == Status::kCorrupt);
  CHECK(std::strstr(why, "state encoding") != nullptr);
  // The action map: the file's bounds are read (lambda_obs max, the 10th double), and nonsense is
  // refused: a hold of 0 frames, a log scale from 0, bounds out of order.
  REQUIRE(decode_policy(fx.file.data(), fx.file.size(), out.get(), &enc, &why) == Status::kOk);
  CHECK(enc.action.w_max.lambda_obs == models::VehicleModel{}.weights_max.lambda_obs);
  CHECK(enc.action.hold_frames == ActionMap{}.hold_frames);
  auto wide = with_value<double>(fx.file, action_at + 9 * 8, 9000.0);
  REQUIRE(decode_policy(wide.data(), wide.size(), out.get(), &enc, &why) == Status::kOk);
  CHECK(enc.action.w_max.lambda_obs == 9000.0);
  for (const auto& f : {with_value<std::uint16_t>(fx.file, action_at + 82, 0),
                        with_value<double>(fx.file, action_at + 4 * 8, 0.0),
                        with_value<double>(fx.file, action_at + 9 * 8, 1.0)}) {
    CHECK(decode_policy(f.data(), f.size(), out.get(), &enc, &why) == Status::kCorrupt);
    CHECK(std::strstr(why, "action map") != nullptr);
  }
  auto zp = fx.file;
  const std::int32_t bad_zp = 1000;
  std::memcpy(zp.data() + first_scale + 4, &bad_zp, 4);  // encoder in_zp (int8 input)
  fix_crc(&zp);
  CHECK(decode_policy(zp.data(), zp.size(), out.get(), &enc, &why) == Status::kCorrupt);
  // The unmodified file still decodes: the ranges hold for a real quantised network.
  CHECK(decode_policy(fx.file.data(), fx.file.size(), out.get(), &enc, &why) == Status::kOk);
}

TEST_CASE("the policy task falls back to the static weights without a good policy", "[policy][fault]") {
  Fixture fx;
  static PolicyTask task;
  const std::vector<float> pano(kPanoInputs, 5.0f);
  const models::VehicleModel model{};
  models::MpcWeights fallback{}, w{};
  fallback.lambda_obs = 1234.0;
  CHECK(task.step(observation(pano), model, fallback, &w) == Status::kSkipped);
  CHECK(w.lambda_obs == 1234.0);
  CHECK(task.stats().load_status == Status::kEmpty);
  auto bad = fx.file;
  bad[5000] ^= 1;
  CHECK(task.load(bad.data(), bad.size()) == Status::kCorrupt);
  CHECK_FALSE(task.loaded());
  CHECK(std::string(task.stats().load_error).find("checksum") != std::string::npos);
  CHECK(task.step(observation(pano), model, fallback, &w) == Status::kSkipped);
  CHECK(task.stats().fallback_frames == 2);
  // A good file: the weights come from the network and stay inside [W_min, W_max].
  REQUIRE(task.load(fx.file.data(), fx.file.size()) == Status::kOk);
  const Status st = task.step(observation(pano), model, fallback, &w);
  CHECK((st == Status::kOk || st == Status::kDegraded));
  CHECK(task.stats().inferences == 1);
  CHECK(w.lambda_obs != 1234.0);
  CHECK(w.lambda_obs >= model.weights_min.lambda_obs);
  CHECK(w.lambda_obs <= model.weights_max.lambda_obs);
  CHECK(w.lambda_p >= model.weights_min.lambda_p);
  CHECK(w.lambda_p <= model.weights_max.lambda_p);
  // The weights are the file's map (log-linear) of the network's own actions.
  models::MpcWeights expect{};
  const ActionMap m = task.encoding().action;
  CHECK(m.log_scale);
  weights_from_actions(task.last_actions(), m.w_min, m.w_max, &expect, m.log_scale);
  CHECK(w.lambda_v == expect.lambda_v);
  CHECK(w.lambda_obs == expect.lambda_obs);
  // A decision holds for hold_frames frames: the next ones keep its weights without inferring.
  const models::MpcWeights first = w;
  for (int i = 1; i < m.hold_frames; ++i) {
    CHECK(task.step(observation(pano), model, fallback, &w) == st);
    CHECK(w.lambda_obs == first.lambda_obs);
  }
  CHECK(task.stats().inferences == 1);
  CHECK(task.stats().held_frames == static_cast<std::uint64_t>(m.hold_frames - 1));
  (void)task.step(observation(pano), model, fallback, &w);
  CHECK(task.stats().inferences == 2);
  // A bad load later keeps the good policy running.
  CHECK(task.load(bad.data(), 100) == Status::kCorrupt);
  CHECK(task.loaded());
}

TEST_CASE("the state encoding follows the paper's s_int and s_ext", "[policy]") {
  std::vector<float> pano(kPanoInputs, 1e30f);  // empty: far
  pano[0] = 5.0f;
  pano[1] = 100.0f;
  pano[2] = std::nanf("");
  const StateEncoding enc{};
  PolicyInput in;
  std::uint64_t bad = 0;
  auto o = observation(pano);
  CHECK(encode_state(enc, o, &in, &bad) == Status::kDegraded);  // the NaN pixel
  CHECK(bad == 1);
  CHECK(in.pano[0] == Approx(5.0f / enc.pano_range_max_m));
  CHECK(in.pano[1] == 1.0f);
  CHECK(in.pano[2] == 1.0f);
  CHECK(in.pano[3] == 1.0f);
  // Heading frame at yaw 90 deg: world +x is body-heading -y.
  const double T = enc.goal_horizon_s;
  CHECK(in.state[0] == Approx(0.0).margin(1e-6));
  CHECK(in.state[1] == Approx(T / enc.dp_scale_m));   // the goal is ahead in world x: dp = -v T -> +y in heading
  CHECK(in.state[4] == Approx(-1.0 / enc.v_scale_m_s));  // v = +x world
  CHECK(in.state[6] == Approx(2.0 / enc.a_scale_m_s2));  // a = +y world -> +x heading
  CHECK(in.state[9] == Approx(1.0));  // sin yaw
  CHECK(in.state[10] == Approx(0.0).margin(1e-6));
  CHECK(in.state[11] == Approx(4.0 / enc.yaw_rate_scale_rad_s));
  CHECK(in.state[12] == Approx(2.0 / enc.c_obs_decades));  // log10(100)
  CHECK(in.state[13] == Approx(0.1));                      // one tenth of a decade per offset here
  CHECK(in.state[19] == Approx(0.7));
  // Coverage per offset, the LIO's information (flag, decades), the best heading and its gain.
  CHECK(in.state[20] == Approx(0.0));
  CHECK(in.state[27] == Approx(0.7));
  CHECK(in.state[28] == 1.0f);
  CHECK(in.state[29] == Approx(3.0 / enc.info_decades));
  CHECK(in.state[30] == Approx(-1.0));  // best at -90 deg
  CHECK(in.state[31] == Approx(0.0).margin(1e-6));
  CHECK(in.state[32] == Approx(1.0 / enc.c_obs_decades));  // one decade better there
  // Non-finite kinematics are replaced and counted; nothing non-finite reaches the network.
  o.v_world_m_s.x() = std::nan("");
  o.c_obs_valid = false;
  bad = 0;
  pano[2] = 3.0f;
  CHECK(encode_state(enc, o, &in, &bad) == Status::kDegraded);
  CHECK(bad >= 1);
  for (float v : in.state) CHECK(std::isfinite(v));
  CHECK(in.state[12] == 0.0f);
  CHECK(in.state[27] == 0.0f);  // no sweep: no coverage to report
  CHECK(in.state[31] == 1.0f);  // nor a best heading (cos 0)
}

TEST_CASE("aware quantize refuses degenerate calibration sets", "[policy][fault]") {
  auto fp = std::make_unique<FloatPolicy>();
  q::random_policy(3, fp.get());
  auto qp = std::make_unique<QuantPolicy>();
  std::string err;
  const std::vector<PolicyInput> zeros(64);  // all-zero states: every range would be zero wide
  CHECK_FALSE(q::quantize_policy(*fp, zeros, {}, qp.get(), nullptr, &err));
  CHECK(err.find("every input is zero") != std::string::npos);
  std::vector<PolicyInput> same(64, q::synthetic_states(3, 1)[0]);
  CHECK_FALSE(q::quantize_policy(*fp, same, {}, qp.get(), nullptr, &err));
  CHECK(err.find("every state is the same") != std::string::npos);
  CHECK_FALSE(q::quantize_policy(*fp, q::synthetic_states(3, 10), {}, qp.get(), nullptr, &err));
  CHECK(err.find("fewer than 16") != std::string::npos);
  auto nan = q::synthetic_states(3, 30);
  nan[7].state[2] = std::nanf("");
  CHECK_FALSE(q::quantize_policy(*fp, nan, {}, qp.get(), nullptr, &err));
  CHECK(err.find("NaN") != std::string::npos);
  CHECK(q::quantize_policy(*fp, q::synthetic_states(3, 30), {}, qp.get(), nullptr, &err));
}
