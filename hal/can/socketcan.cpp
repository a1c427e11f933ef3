#include "hal/can/socketcan.hpp"
#include "hal/can/rx_time.hpp"

#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>

namespace aware::hal {
namespace {
void set_why(char* why, std::size_t len, const char* fmt, const char* a, const char* b) {
  if (why != nullptr && len > 0) std::snprintf(why, len, fmt, a, b);
}
}  // namespace

bool SocketCanBus::available() {
  const int s = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (s < 0) return false;
  ::close(s);
  return true;
}

Status SocketCanBus::open(const char* iface, bool fd, char* why, std::size_t why_len) {
  close();
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    const bool no_family = errno == EAFNOSUPPORT || errno == EPROTONOSUPPORT;
    set_why(why, why_len, no_family ? "socketcan:%s: this kernel has no AF_CAN (%s); load the can and can-raw modules, "
                                      "or use --can udp"
                                    : "socketcan:%s: socket: %s",
            iface, std::strerror(errno));
    return no_family ? Status::kUnavailable : Status::kIoError;
  }
  ifreq ifr{};
  if (std::strlen(iface) >= sizeof(ifr.ifr_name)) {
    set_why(why, why_len, "socketcan:%s: %s", iface, "interface name too long");
    close();
    return Status::kInvalidArgument;
  }
  std::strncpy(ifr.ifr_name, iface, sizeof(ifr.ifr_name) - 1);
  if (ioctl(fd_, SIOCGIFINDEX, &ifr) != 0) {
    set_why(why, why_len, "socketcan:%s: no such interface (%s)", iface, std::strerror(errno));
    close();
    return Status::kInvalidArgument;
  }
  const int on = 1;
  const can_err_mask_t err_mask = CAN_ERR_MASK;
  if ((fd && setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) != 0) ||
      setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) != 0 ||
      setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) != 0) {
    set_why(why, why_len, "socketcan:%s: socket options (%s); is the interface FD-capable?", iface, std::strerror(errno));
    close();
    return Status::kIoError;
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    set_why(why, why_len, "socketcan:%s: bind: %s", iface, std::strerror(errno));
    close();
    return Status::kIoError;
  }
  fd_frames_ = fd;
  return Status::kOk;
}

void SocketCanBus::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

Status SocketCanBus::send(const CanFrame& f) {
  if (fd_ < 0) return Status::kUnavailable;
  if ((f.fd && !fd_frames_) || f.len > (f.fd ? 64 : 8) || (f.fd && fd_len(f.len) != f.len)) {
    ++stats_.tx_dropped;
    return Status::kInvalidArgument;
  }
  canfd_frame fr{};
  fr.can_id = f.id | (f.extended ? CAN_EFF_FLAG : 0u) | (f.remote ? CAN_RTR_FLAG : 0u);
  fr.len = f.len;
  fr.flags = static_cast<__u8>((f.brs ? CANFD_BRS : 0) | (f.esi ? CANFD_ESI : 0));
  std::memcpy(fr.data, f.data.data(), f.len);
  const std::size_t size = f.fd ? CANFD_MTU : CAN_MTU;
  const ssize_t n = ::write(fd_, &fr, size);
  if (n != static_cast<ssize_t>(size)) {
    ++stats_.tx_dropped;
    return errno == EAGAIN || errno == ENOBUFS ? Status::kOverflow : Status::kIoError;
  }
  ++stats_.tx;
  return Status::kOk;
}

Status SocketCanBus::receive(CanFrame* f) {
  if (fd_ < 0) return Status::kUnavailable;
  canfd_frame fr{};
  iovec iov{&fr, sizeof(fr)};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof(control);
  const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
  if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK ? Status::kEmpty : Status::kIoError;
  if (n != CAN_MTU && n != CANFD_MTU) {
    ++stats_.rx_malformed;
    return Status::kCorrupt;
  }
  *f = CanFrame{};
  f->fd = n == CANFD_MTU;
  f->extended = (fr.can_id & CAN_EFF_FLAG) != 0;
  f->remote = (fr.can_id & CAN_RTR_FLAG) != 0;
  f->error = (fr.can_id & CAN_ERR_FLAG) != 0;
  f->id = fr.can_id & (f->error ? CAN_ERR_MASK : (f->extended ? CAN_EFF_MASK : CAN_SFF_MASK));
  f->len = fr.len > 64 ? 64 : fr.len;
  f->brs = (fr.flags & CANFD_BRS) != 0;
  f->esi = (fr.flags & CANFD_ESI) != 0;
  std::memcpy(f->data.data(), fr.data, f->len);
  f->rx_time = rx_time_monotonic(&msg);
  if (f->error) ++stats_.rx_error_frames;
  ++stats_.rx;
  return Status::kOk;
}

Status SocketCanBus::set_filters(const CanFilter* filters, int n) {
  if (fd_ < 0) return Status::kUnavailable;
  if (n < 0 || n > kMaxCanFilters || (n > 0 && filters == nullptr)) return Status::kInvalidArgument;
  can_filter kf[kMaxCanFilters];
  for (int i = 0; i < n; ++i) {
    kf[i].can_id = filters[i].id;
    kf[i].can_mask = filters[i].mask;
  }
  // n == 0: the kernel's default (everything) is restored with one match-all filter.
  can_filter all{0, 0};
  const int r = n == 0 ? setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, &all, sizeof(all))
                       : setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, kf, static_cast<socklen_t>(sizeof(can_filter) * n));
  return r == 0 ? Status::kOk : Status::kIoError;
}

}  // namespace aware::hal
