// A FIFO ring with compile-time capacity. Two explicit overflow policies: push() rejects the new
// element, push_overwrite() drops the oldest. Both count what was lost.
#pragma once

#include <array>
#include <cassert>
#include <cstddef>
#include <cstdint>

#include "core/status.hpp"

namespace aware {

template <class T, std::size_t Capacity>
class RingBuffer {
  static_assert(Capacity > 0, "capacity must be positive");

 public:
  using value_type = T;
  static constexpr std::size_t kCapacity = Capacity;

  constexpr std::size_t size() const { return size_; }
  static constexpr std::size_t capacity() { return Capacity; }
  constexpr bool empty() const { return size_ == 0; }
  constexpr bool full() const { return size_ == Capacity; }
  constexpr std::uint64_t rejected() const { return rejected_; }
  constexpr std::uint64_t dropped_oldest() const { return dropped_; }

  // Appends; when full the incoming element is rejected (kOverflow) and counted.
  [[nodiscard]] constexpr Status push(const T& v) {
    if (size_ == Capacity) {
      ++rejected_;
      return Status::kOverflow;
    }
    data_[index(size_)] = v;
    ++size_;
    return Status::kOk;
  }

  // Appends; when full the oldest element is dropped to make room (returns kOverflow, counted).
  constexpr Status push_overwrite(const T& v) {
    if (size_ == Capacity) {
      data_[head_] = v;
      head_ = (head_ + 1) % Capacity;
      ++dropped_;
      return Status::kOverflow;
    }
    data_[index(size_)] = v;
    ++size_;
    return Status::kOk;
  }

  [[nodiscard]] constexpr Status pop_front(T* out = nullptr) {
    if (size_ == 0) return Status::kEmpty;
    if (out != nullptr) *out = data_[head_];
    head_ = (head_ + 1) % Capacity;
    --size_;
    return Status::kOk;
  }

  // Drops the n oldest elements (all if n >= size()).
  constexpr void drop_front(std::size_t n) {
    if (n >= size_) {
      clear();
      return;
    }
    head_ = (head_ + n) % Capacity;
    size_ -= n;
  }

  constexpr void clear() {
    head_ = 0;
    size_ = 0;
  }

  // i = 0 is the oldest element. Unchecked in release (asserted in debug).
  constexpr T& operator[](std::size_t i) {
    assert(i < size_);
    return data_[index(i)];
  }
  constexpr const T& operator[](std::size_t i) const {
    assert(i < size_);
    return data_[index(i)];
  }
  constexpr const T* at(std::size_t i) const { return i < size_ ? &data_[index(i)] : nullptr; }
  constexpr const T& front() const {
    assert(size_ > 0);
    return data_[head_];
  }
  constexpr const T& back() const {
    assert(size_ > 0);
    return data_[index(size_ - 1)];
  }

 private:
  constexpr std::size_t index(std::size_t i) const { return (head_ + i) % Capacity; }

  std::array<T, Capacity> data_{};
  std::size_t head_ = 0;
  std::size_t size_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace aware
