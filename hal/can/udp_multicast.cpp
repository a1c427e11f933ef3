#include "hal/can/udp_multicast.hpp"
#include "hal/can/rx_time.hpp"

#define MSGPACK_NO_BOOST 1
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <msgpack.hpp>

namespace aware::hal {
namespace {

// A msgpack output stream over a fixed buffer (packer needs only write()).
struct FixedStream {
  std::uint8_t* p;
  std::size_t cap, n = 0;
  bool overflow = false;
  void write(const char* d, std::size_t k) {
    if (n + k > cap) {
      overflow = true;
      return;
    }
    std::memcpy(p + n, d, k);
    n += k;
  }
};

// Reads the one map python-can sends, key by key; unknown keys are ignored, missing required
// ones or wrong types make the frame malformed.
struct FrameVisitor : msgpack::null_visitor {
  enum Key { kNone, kTimestamp, kId, kExtended, kRemote, kError, kChannel, kDlc, kData, kFd, kBrs, kEsi, kOther };
  CanFrame* f;
  double* ts;
  int depth = 0;
  bool in_key = false, bad = false;
  Key key = kNone;
  unsigned seen = 0;  // bit per key
  explicit FrameVisitor(CanFrame* frame, double* timestamp) : f(frame), ts(timestamp) {}

  bool start_map(std::uint32_t) {
    if (++depth > 1) bad = true;  // no nested maps in a frame
    return !bad;
  }
  bool end_map() {
    --depth;
    return true;
  }
  bool start_array(std::uint32_t) {
    bad = true;  // python-can never sends arrays
    return false;
  }
  bool start_map_key() {
    in_key = true;
    return true;
  }
  bool end_map_key() {
    in_key = false;
    return true;
  }
  bool visit_str(const char* v, std::uint32_t size) {
    if (!in_key) return key == kChannel || key == kOther;  // a channel name: accepted, not used
    struct Name {
      const char* s;
      Key k;
    };
    static constexpr Name kNames[] = {{"timestamp", kTimestamp},  {"arbitration_id", kId},
                                      {"is_extended_id", kExtended}, {"is_remote_frame", kRemote},
                                      {"is_error_frame", kError},   {"channel", kChannel},
                                      {"dlc", kDlc},                {"data", kData},
                                      {"is_fd", kFd},               {"bitrate_switch", kBrs},
                                      {"error_state_indicator", kEsi}};
    key = kOther;
    for (const auto& n : kNames)
      if (std::strlen(n.s) == size && std::memcmp(n.s, v, size) == 0) key = n.k;
    return true;
  }
  void mark() { seen |= 1u << key; }
  bool visit_boolean(bool v) {
    if (in_key) return fail();
    switch (key) {
      case kExtended: f->extended = v; break;
      case kRemote: f->remote = v; break;
      case kError: f->error = v; break;
      case kFd: f->fd = v; break;
      case kBrs: f->brs = v; break;
      case kEsi: f->esi = v; break;
      case kChannel: case kOther: return true;
      default: return fail();
    }
    mark();
    return true;
  }
  bool visit_positive_integer(std::uint64_t v) {
    if (in_key) return fail();
    switch (key) {
      case kId:
        if (v > 0x1FFFFFFFu) return fail();
        f->id = static_cast<std::uint32_t>(v);
        break;
      case kDlc:
        if (v > 64) return fail();
        f->len = static_cast<std::uint8_t>(v);
        break;
      case kTimestamp: *ts = static_cast<double>(v); break;
      case kChannel: case kOther: return true;
      default: return fail();
    }
    mark();
    return true;
  }
  bool visit_negative_integer(std::int64_t v) {
    if (key == kTimestamp && !in_key) {  // msgpack-cxx packs integral doubles as integers
      *ts = static_cast<double>(v);
      mark();
      return true;
    }
    return key == kChannel || key == kOther ? true : fail();
  }
  bool visit_float32(float v) { return visit_float64(v); }
  bool visit_float64(double v) {
    if (key == kTimestamp) {
      *ts = v;
      mark();
      return true;
    }
    return key == kChannel || key == kOther ? true : fail();
  }
  bool visit_nil() { return key == kChannel || key == kOther ? true : fail(); }
  bool visit_bin(const char* v, std::uint32_t size) {
    if (key != kData) return key == kOther ? true : fail();
    if (size > 64) return fail();
    std::memcpy(f->data.data(), v, size);
    data_len = size;
    mark();
    return true;
  }
  bool visit_ext(const char*, std::uint32_t) { return key == kOther ? true : fail(); }
  void parse_error(std::size_t, std::size_t) { bad = true; }
  void insufficient_bytes(std::size_t, std::size_t) { bad = true; }
  bool fail() {
    bad = true;
    return false;
  }
  std::uint32_t data_len = 0;
};

double realtime_s() {
  timespec t{};
  clock_gettime(CLOCK_REALTIME, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void set_why(char* why, std::size_t len, const char* what, const char* detail) {
  if (why != nullptr && len > 0) std::snprintf(why, len, "%s: %s", what, detail);
}

}  // namespace

Status udp_encode_frame(const CanFrame& f, double timestamp_s, std::uint8_t* buf, std::size_t cap, std::size_t* n) {
  if (f.len > (f.fd ? 64 : 8) || (f.fd && fd_len(f.len) != f.len)) return Status::kInvalidArgument;
  FixedStream s{buf, cap};
  msgpack::packer<FixedStream> pk(s);
  pk.pack_map(11);
  pk.pack("timestamp");
  pk.pack_double(timestamp_s);
  pk.pack("arbitration_id");
  pk.pack_uint32(f.id);
  pk.pack("is_extended_id");
  pk.pack(f.extended);
  pk.pack("is_remote_frame");
  pk.pack(f.remote);
  pk.pack("is_error_frame");
  pk.pack(f.error);
  pk.pack("channel");
  pk.pack_nil();
  pk.pack("dlc");  // python-can's dlc is the payload length in bytes
  pk.pack_uint8(f.len);
  pk.pack("data");
  pk.pack_bin(f.len);
  pk.pack_bin_body(reinterpret_cast<const char*>(f.data.data()), f.len);
  pk.pack("is_fd");
  pk.pack(f.fd);
  pk.pack("bitrate_switch");
  pk.pack(f.brs);
  pk.pack("error_state_indicator");
  pk.pack(f.esi);
  if (s.overflow) return Status::kOverflow;
  *n = s.n;
  return Status::kOk;
}

Status udp_decode_frame(const std::uint8_t* buf, std::size_t n, CanFrame* f, double* timestamp_s) {
  *f = CanFrame{};
  double ts = 0.0;
  FrameVisitor v(f, &ts);
  std::size_t off = 0;
  bool ok = false;
  try {
    ok = msgpack::parse(reinterpret_cast<const char*>(buf), n, off, v);
  } catch (...) {  // e.g. depth or size limits; nothing may escape into the caller
    return Status::kCorrupt;
  }
  if (!ok || v.bad || off != n) return Status::kCorrupt;
  const unsigned required = (1u << FrameVisitor::kId) | (1u << FrameVisitor::kData);
  if ((v.seen & required) != required) return Status::kCorrupt;
  // python-can sends dlc == len(data); accept a missing dlc, refuse a mismatch.
  if ((v.seen & (1u << FrameVisitor::kDlc)) != 0 && f->len != v.data_len) return Status::kCorrupt;
  f->len = static_cast<std::uint8_t>(v.data_len);
  if (!f->fd && f->len > 8) return Status::kCorrupt;
  if (f->fd && fd_len(f->len) != f->len) return Status::kCorrupt;
  if (!f->extended && f->id > 0x7FF) return Status::kCorrupt;
  if (timestamp_s != nullptr) *timestamp_s = ts;
  return Status::kOk;
}

Status UdpMulticastBus::open(const char* group, std::uint16_t port, int ttl, char* why, std::size_t why_len) {
  close();
  sockaddr_in g{};
  g.sin_family = AF_INET;
  g.sin_port = htons(port);
  if (inet_pton(AF_INET, group, &g.sin_addr) != 1 || !IN_MULTICAST(ntohl(g.sin_addr.s_addr))) {
    set_why(why, why_len, group, "not an IPv4 multicast address (224.0.0.0/4)");
    return Status::kInvalidArgument;
  }
  static_assert(sizeof(g) <= sizeof(group_addr_));
  std::memcpy(group_addr_, &g, sizeof(g));
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  tx_fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0 || tx_fd_ < 0) {
    set_why(why, why_len, "udp multicast socket", std::strerror(errno));
    close();
    return Status::kIoError;
  }
  const int one = 1;
  const unsigned char t = static_cast<unsigned char>(ttl < 0 ? 1 : (ttl > 255 ? 255 : ttl));
  sockaddr_in any{};
  any.sin_family = AF_INET;
  any.sin_port = htons(port);
  any.sin_addr.s_addr = htonl(INADDR_ANY);
  ip_mreq mreq{};
  mreq.imr_multiaddr = g.sin_addr;
  mreq.imr_interface.s_addr = htonl(INADDR_ANY);
  if (setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one)) != 0 ||
      setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof(one)) != 0 ||
      bind(fd_, reinterpret_cast<const sockaddr*>(&any), sizeof(any)) != 0 ||
      setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof(mreq)) != 0 ||
      setsockopt(tx_fd_, IPPROTO_IP, IP_MULTICAST_TTL, &t, sizeof(t)) != 0) {
    set_why(why, why_len, "udp multicast setup (bind/join)", std::strerror(errno));
    close();
    return Status::kIoError;
  }
  // A LiDAR scan arrives as a burst of a few hundred datagrams: a deep receive buffer (forced
  // where we may, else as large as the system allows).
  const int rcvbuf = 8 << 20;
  if (setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof(rcvbuf)) != 0)
    (void)setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
  // Our own datagrams come back through the loopback (other processes on this host must see
  // them); they are recognised by the sending socket's port.
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_addr.s_addr = htonl(INADDR_ANY);
  socklen_t len = sizeof(local);
  if (bind(tx_fd_, reinterpret_cast<const sockaddr*>(&local), sizeof(local)) != 0 ||
      getsockname(tx_fd_, reinterpret_cast<sockaddr*>(&local), &len) != 0) {
    set_why(why, why_len, "udp multicast send socket", std::strerror(errno));
    close();
    return Status::kIoError;
  }
  tx_port_ = ntohs(local.sin_port);
  const int sndbuf = 4 << 20;
  if (setsockopt(tx_fd_, SOL_SOCKET, SO_SNDBUFFORCE, &sndbuf, sizeof(sndbuf)) != 0)
    (void)setsockopt(tx_fd_, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof(sndbuf));
  return Status::kOk;
}

void UdpMulticastBus::close() {
  if (fd_ >= 0) ::close(fd_);
  if (tx_fd_ >= 0) ::close(tx_fd_);
  fd_ = tx_fd_ = -1;
}

Status UdpMulticastBus::send(const CanFrame& f) {
  if (tx_fd_ < 0) return Status::kUnavailable;
  std::size_t n = 0;
  const Status st = udp_encode_frame(f, realtime_s(), tx_buf_, sizeof(tx_buf_), &n);
  if (st != Status::kOk) {
    ++stats_.tx_dropped;
    return st;
  }
  const ssize_t sent = ::sendto(tx_fd_, tx_buf_, n, 0, reinterpret_cast<const sockaddr*>(group_addr_), sizeof(sockaddr_in));
  if (sent != static_cast<ssize_t>(n)) {
    ++stats_.tx_dropped;
    return errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS ? Status::kOverflow : Status::kIoError;
  }
  ++stats_.tx;
  return Status::kOk;
}

bool udp_peek_id(const std::uint8_t* buf, std::size_t n, std::uint32_t* id) {
  // python-can packs "arbitration_id" before "data", and the float timestamp before it cannot hold
  // the key's 15 bytes: the first occurrence is the key. Its value: a msgpack unsigned integer.
  static constexpr char kKey[] = "\xae" "arbitration_id";
  constexpr std::size_t kKeyLen = sizeof kKey - 1;
  const void* at = n >= kKeyLen ? ::memmem(buf, n, kKey, kKeyLen) : nullptr;
  if (at == nullptr) return false;
  const std::size_t i = static_cast<std::size_t>(static_cast<const std::uint8_t*>(at) - buf) + kKeyLen;
  if (i >= n) return false;
  const std::uint8_t t = buf[i];
  const auto be = [&](std::size_t bytes) {
    std::uint32_t v = 0;
    for (std::size_t k = 1; k <= bytes; ++k) v = (v << 8) | buf[i + k];
    return v;
  };
  if (t < 0x80) {
    *id = t;
  } else if (t == 0xcc && i + 1 < n) {
    *id = be(1);
  } else if (t == 0xcd && i + 2 < n) {
    *id = be(2);
  } else if (t == 0xce && i + 4 < n) {
    *id = be(4);
  } else {
    return false;
  }
  return true;
}

bool UdpMulticastBus::pass(std::uint32_t id) const {
  if (n_filters_ == 0) return true;
  for (int i = 0; i < n_filters_; ++i)
    if ((id & filters_[i].mask) == (filters_[i].id & filters_[i].mask)) return true;
  return false;
}

Status UdpMulticastBus::receive(CanFrame* f) {
  if (fd_ < 0) return Status::kUnavailable;
  for (;;) {
    sockaddr_in src{};
    iovec iov{rx_buf_, sizeof(rx_buf_)};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
    msghdr msg{};
    msg.msg_name = &src;
    msg.msg_namelen = sizeof(src);
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK ? Status::kEmpty : Status::kIoError;
    if (ntohs(src.sin_port) == tx_port_) {
      ++stats_.rx_own;
      continue;
    }
    const TimeNs rx_time = rx_time_monotonic(&msg);
    // With filters set, a frame they refuse is skipped before the full decode: as a kernel filter
    // would on SocketCAN, a burst of other traffic costs a lookup per datagram, not a decode.
    std::uint32_t peeked = 0;
    if (n_filters_ > 0 && udp_peek_id(rx_buf_, static_cast<std::size_t>(n), &peeked) && !pass(peeked)) {
      ++stats_.rx_filtered;
      continue;
    }
    if (static_cast<std::size_t>(n) > kUdpMaxDatagram || (msg.msg_flags & MSG_TRUNC) != 0 ||
        udp_decode_frame(rx_buf_, static_cast<std::size_t>(n), f, nullptr) != Status::kOk) {
      ++stats_.rx_malformed;
      continue;
    }
    f->rx_time = rx_time;
    if (f->error) ++stats_.rx_error_frames;
    if (!pass(f->id)) {
      ++stats_.rx_filtered;
      continue;
    }
    ++stats_.rx;
    return Status::kOk;
  }
}

Status UdpMulticastBus::set_filters(const CanFilter* filters, int n) {
  if (n < 0 || n > kMaxCanFilters || (n > 0 && filters == nullptr)) return Status::kInvalidArgument;
  for (int i = 0; i < n; ++i) filters_[i] = filters[i];
  n_filters_ = n;
  return Status::kOk;
}

}  // namespace aware::hal
