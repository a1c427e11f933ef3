#include "tasks/policy/policy_file.hpp"

#include <array>
#include <cmath>
#include <cstring>

#include "core/crc.hpp"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the policy file is little-endian; add byte swaps");

namespace aware::tasks::policy {
namespace {

constexpr char kMagic[8] = {'A', 'W', 'A', 'R', 'E', 'P', 'O', 'L'};

struct Writer {
  std::uint8_t* p;
  std::size_t cap, n = 0;
  bool ok = true;
  template <typename T>
  void put(const T& v) { bytes(&v, sizeof(T)); }
  void bytes(const void* src, std::size_t k) {
    if (!ok || n + k > cap) {
      ok = false;
      return;
    }
    std::memcpy(p + n, src, k);
    n += k;
  }
};

struct Reader {
  const std::uint8_t* p;
  std::size_t size, n = 0;
  bool ok = true;
  template <typename T>
  T get() {
    T v{};
    bytes(&v, sizeof(T));
    return v;
  }
  void bytes(void* dst, std::size_t k) {
    if (!ok || n + k > size) {
      ok = false;
      return;
    }
    std::memcpy(dst, p + n, k);
    n += k;
  }
};

struct LayerShape {
  std::uint32_t in, out;
  Activation act;
  std::uint8_t in_bits;
};

// The network of this build, in file order.
constexpr LayerShape kShapes[5] = {{kPanoInputs, kEncoderOut, Activation::kClipUnit, 8},
                                   {kEncoderOut + kStateInputs, 256, Activation::kRelu, 16},
                                   {256, 256, Activation::kRelu, 16},
                                   {256, 128, Activation::kRelu, 16},
                                   {128, kActions, Activation::kTanhOut, 16}};

template <typename P, typename F>
void for_each_layer(P& p, F&& f) {
  f(p.enc, kShapes[0]);
  f(p.l1, kShapes[1]);
  f(p.l2, kShapes[2]);
  f(p.l3, kShapes[3]);
  f(p.out, kShapes[4]);
}

std::array<double*, 5> weight_fields(models::MpcWeights* w) {
  return {&w->lambda_p, &w->lambda_v, &w->lambda_a, &w->lambda_yaw_rate, &w->lambda_obs};
}

void put_encoding(Writer* w, const StateEncoding& e) {
  for (float v : {e.pano_range_max_m, e.goal_horizon_s, e.dp_scale_m, e.v_scale_m_s, e.a_scale_m_s2,
                  e.yaw_rate_scale_rad_s, e.c_obs_decades, e.info_decades})
    w->put(v);
  ActionMap a = e.action;
  for (double* v : weight_fields(&a.w_min)) w->put(*v);
  for (double* v : weight_fields(&a.w_max)) w->put(*v);
  w->put(static_cast<std::uint8_t>(a.log_scale ? 1 : 0));
  w->put(std::uint8_t{0});
  w->put(static_cast<std::uint16_t>(a.hold_frames));
}

// A valid checksum says the file is what was written, not that it is sane: every scale must lie in
// a range a trained network can have (a state scale of 1e-30 would saturate every input).
bool plausible_scale(float v, float lo, float hi) { return std::isfinite(v) && v >= lo && v <= hi; }

bool get_encoding(Reader* r, StateEncoding* e) {
  float* f[] = {&e->pano_range_max_m, &e->goal_horizon_s, &e->dp_scale_m, &e->v_scale_m_s, &e->a_scale_m_s2,
                &e->yaw_rate_scale_rad_s, &e->c_obs_decades, &e->info_decades};
  bool ok = true;
  for (float* v : f) {
    *v = r->get<float>();
    ok = ok && plausible_scale(*v, 1e-3f, 1e5f);
  }
  return ok;
}

// The action map: bounds finite, ordered, within 1e-6..1e6 (positive for a log scale), a hold of
// 1..kHoldFramesMax frames.
bool get_action_map(Reader* r, ActionMap* a) {
  auto lo = weight_fields(&a->w_min), hi = weight_fields(&a->w_max);
  for (double* v : lo) *v = r->get<double>();
  for (double* v : hi) *v = r->get<double>();
  const std::uint8_t log_scale = r->get<std::uint8_t>(), reserved = r->get<std::uint8_t>();
  const std::uint16_t hold = r->get<std::uint16_t>();
  a->log_scale = log_scale == 1;
  a->hold_frames = hold;
  bool ok = log_scale <= 1 && reserved == 0 && hold >= 1 && hold <= kHoldFramesMax;
  for (std::size_t i = 0; i < lo.size(); ++i) {
    const double l = *lo[i], h = *hi[i];
    ok = ok && std::isfinite(l) && std::isfinite(h) && l < h && std::fabs(l) <= 1e6 && std::fabs(h) <= 1e6 &&
         (!a->log_scale || l >= 1e-6);
  }
  return ok;
}

void put_header(Writer* w, PolicyFileKind kind, std::uint32_t total, const StateEncoding& enc) {
  w->bytes(kMagic, sizeof(kMagic));
  w->put(kPolicyFileVersion);
  w->put(static_cast<std::uint16_t>(kind));
  w->put(total);
  w->put(std::uint32_t{5});
  for (const auto& s : kShapes) {
    w->put(s.in);
    w->put(s.out);
    w->put(static_cast<std::uint8_t>(s.act));
    w->put(s.in_bits);
    w->put(std::uint16_t{0});
  }
  put_encoding(w, enc);
}

Status get_header(Reader* r, PolicyFileKind kind, std::size_t expected, StateEncoding* enc, const char** why) {
  const auto fail = [&](Status st, const char* reason) {
    *why = reason;
    return st;
  };
  if (r->size < detail::kHeaderBytes + 4) return fail(Status::kCorrupt, "file too short for a policy header");
  char magic[8];
  r->bytes(magic, sizeof(magic));
  if (std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) return fail(Status::kCorrupt, "not a policy file (bad magic)");
  const auto version = r->get<std::uint16_t>();
  const auto k = r->get<std::uint16_t>();
  const auto total = r->get<std::uint32_t>();
  if (version == 1)
    return fail(Status::kInvalidArgument,
                "policy file version 1 (20 state inputs, linear actions): this build reads version 2; retrain "
                "(aware train) or use a policy written by this build");
  if (version != kPolicyFileVersion) return fail(Status::kInvalidArgument, "unsupported policy file version");
  if (k != static_cast<std::uint16_t>(kind))
    return fail(Status::kInvalidArgument,
                kind == PolicyFileKind::kQuant16x8 ? "not an int8 policy (a float checkpoint? run aware quantize)"
                                                   : "not a float checkpoint");
  if (total != r->size) return fail(Status::kCorrupt, "length field does not match the file size (truncated?)");
  const std::uint32_t crc_stored = [&] {
    std::uint32_t c;
    std::memcpy(&c, r->p + r->size - 4, 4);
    return c;
  }();
  if (crc32(r->p, r->size - 4) != crc_stored) return fail(Status::kCorrupt, "checksum mismatch (corrupt file)");
  if (r->get<std::uint32_t>() != 5) return fail(Status::kInvalidArgument, "layer count differs from this build");
  for (const auto& s : kShapes) {
    const auto in = r->get<std::uint32_t>(), out = r->get<std::uint32_t>();
    const auto act = r->get<std::uint8_t>(), bits = r->get<std::uint8_t>();
    if (r->get<std::uint16_t>() != 0) return fail(Status::kCorrupt, "a reserved field is not zero");
    if (in != s.in || out != s.out || act != static_cast<std::uint8_t>(s.act) || bits != s.in_bits)
      return fail(Status::kInvalidArgument, "network shape differs from this build (3200-128 | 161-256-256-128-5)");
  }
  if (!get_encoding(r, enc)) return fail(Status::kCorrupt, "a state encoding scale is outside 1e-3..1e5 or not finite");
  if (!get_action_map(r, &enc->action))
    return fail(Status::kCorrupt, "the action map is not sane (bounds finite, ordered, positive on a log scale; "
                                  "hold 1..100 frames)");
  if (r->size != expected) return fail(Status::kCorrupt, "file size differs from the network's");
  return Status::kOk;
}

Status finish(Writer* w, std::size_t* written) {
  const std::uint32_t c = crc32(w->p, w->n);
  w->put(c);
  if (!w->ok) return Status::kOverflow;
  *written = w->n;
  return Status::kOk;
}

}  // namespace

Status encode_policy(const QuantPolicy& q, const StateEncoding& enc, std::uint8_t* buf, std::size_t cap,
                     std::size_t* written) {
  Writer w{buf, cap};
  put_header(&w, PolicyFileKind::kQuant16x8, static_cast<std::uint32_t>(kQuantFileBytes), enc);
  for_each_layer(q, [&](const auto& l, const LayerShape& s) {
    w.put(l.in_scale);
    w.put(l.in_zp);
    w.put(l.out_scale);
    w.put(l.out_zp);
    w.bytes(l.w_scale.data(), 4 * s.out);
    w.bytes(l.bias.data(), 4 * s.out);
    for (std::uint32_t o = 0; o < s.out; ++o) w.bytes(l.w.data() + o * l.kInPad, s.in);
  });
  return finish(&w, written);
}

Status encode_policy(const FloatPolicy& f, const StateEncoding& enc, std::uint8_t* buf, std::size_t cap,
                     std::size_t* written) {
  Writer w{buf, cap};
  put_header(&w, PolicyFileKind::kFloat32, static_cast<std::uint32_t>(kFloatFileBytes), enc);
  for_each_layer(f, [&](const auto& l, const LayerShape&) {
    w.bytes(l.w.data(), 4 * l.w.size());
    w.bytes(l.b.data(), 4 * l.b.size());
  });
  return finish(&w, written);
}

Status decode_policy(const std::uint8_t* buf, std::size_t n, QuantPolicy* q, StateEncoding* enc, const char** why) {
  Reader r{buf, n};
  if (const Status st = get_header(&r, PolicyFileKind::kQuant16x8, kQuantFileBytes, enc, why); st != Status::kOk)
    return st;
  bool finite = true;
  for_each_layer(*q, [&](auto& l, const LayerShape& s) {
    l.in_scale = r.get<float>();
    l.in_zp = r.get<std::int32_t>();
    l.out_scale = r.get<float>();
    l.out_zp = r.get<std::int32_t>();
    l.act = s.act;
    r.bytes(l.w_scale.data(), 4 * s.out);
    r.bytes(l.bias.data(), 4 * s.out);
    l.w.fill(0);
    for (std::uint32_t o = 0; o < s.out; ++o) r.bytes(l.w.data() + o * l.kInPad, s.in);
    const std::int32_t zp_max = s.in_bits == 16 ? 32767 : 127;
    finite = finite && plausible_scale(l.in_scale, 1e-12f, 1e6f) && plausible_scale(l.out_scale, 1e-12f, 1e6f) &&
             l.in_zp >= -zp_max - 1 && l.in_zp <= zp_max;
    for (float v : l.w_scale) finite = finite && plausible_scale(v, 1e-12f, 1e6f);
    finalize_layer(&l);
  });
  if (!r.ok || r.n + 4 != n) {
    *why = "layer data does not fill the file";
    return Status::kCorrupt;
  }
  if (!finite) {
    *why = "a scale or zero point is out of range (scales 1e-12..1e6, zero points within the input's bits)";
    return Status::kCorrupt;
  }
  return Status::kOk;
}

Status decode_policy(const std::uint8_t* buf, std::size_t n, FloatPolicy* f, StateEncoding* enc, const char** why) {
  Reader r{buf, n};
  if (const Status st = get_header(&r, PolicyFileKind::kFloat32, kFloatFileBytes, enc, why); st != Status::kOk)
    return st;
  bool finite = true;
  for_each_layer(*f, [&](auto& l, const LayerShape&) {
    r.bytes(l.w.data(), 4 * l.w.size());
    r.bytes(l.b.data(), 4 * l.b.size());
    for (float v : l.w) finite = finite && std::isfinite(v) && std::fabs(v) <= 1e6f;
    for (float v : l.b) finite = finite && std::isfinite(v) && std::fabs(v) <= 1e6f;
  });
  if (!r.ok || r.n + 4 != n) {
    *why = "layer data does not fill the file";
    return Status::kCorrupt;
  }
  if (!finite) {
    *why = "a weight or bias is not finite or beyond 1e6";
    return Status::kCorrupt;
  }
  return Status::kOk;
}

}  // namespace aware::tasks::policy
