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
  o.pano_low_range_m = pano.data();
  return o;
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
  // Valid checksum but another version or another network shape.
  auto v2 = fx.file;
  v2[8] = 2;
  fix_crc(&v2);
  CHECK(decode_policy(v2.data(), v2.size(), out.get(), &enc, &why) == Status::kInvalidArgument);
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
  const std::size_t encoding_at = first_scale - 7 * 4;  // StateEncoding: the 7 floats before the layers
  auto tiny = with_float(encoding_at + 8, 1e-30f);      // dp_scale_m
  CHECK(decode_policy(tiny.data(), tiny.size(), out.get(), &enc, &why) == Status::kCorrupt);
  CHECK(std::strstr(why, "state encoding") != nullptr);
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
  // The weights are the paper's map of the network's own actions.
  models::MpcWeights expect{};
  weights_from_actions(task.last_actions(), model.weights_min, model.weights_max, &expect);
  CHECK(w.lambda_v == expect.lambda_v);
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
  // Non-finite kinematics are replaced and counted; nothing non-finite reaches the network.
  o.v_world_m_s.x() = std::nan("");
  o.c_obs_valid = false;
  bad = 0;
  pano[2] = 3.0f;
  CHECK(encode_state(enc, o, &in, &bad) == Status::kDegraded);
  CHECK(bad >= 1);
  for (float v : in.state) CHECK(std::isfinite(v));
  CHECK(in.state[12] == 0.0f);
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
