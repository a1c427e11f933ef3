// A vector with compile-time capacity and inline storage. Overflow is reported by the return
// value and counted; it never writes past the end.
#pragma once

#include <array>
#include <cassert>
#include <cstddef>
#include <cstdint>

#include "core/status.hpp"

namespace aware {

template <class T, std::size_t Capacity>
class FixedVector {
  static_assert(Capacity > 0, "capacity must be positive");

 public:
  using value_type = T;
  static constexpr std::size_t kCapacity = Capacity;

  constexpr std::size_t size() const { return size_; }
  static constexpr std::size_t capacity() { return Capacity; }
  constexpr bool empty() const { return size_ == 0; }
  constexpr bool full() const { return size_ == Capacity; }
  // Number of push_back calls rejected because the vector was full (since construction or reset_overflows()).
  constexpr std::uint64_t overflows() const { return overflows_; }
  constexpr void reset_overflows() { overflows_ = 0; }

  [[nodiscard]] constexpr Status push_back(const T& v) {
    if (size_ == Capacity) {
      ++overflows_;
      return Status::kOverflow;
    }
    data_[size_++] = v;
    return Status::kOk;
  }

  // Appends a copy of `v` (default: T{}; note Eigen types stay uninitialised) and returns it,
  // or nullptr when full (counted). Lets callers fill large elements in place.
  [[nodiscard]] constexpr T* emplace_back(const T& v = T{}) {
    if (size_ == Capacity) {
      ++overflows_;
      return nullptr;
    }
    data_[size_] = v;
    return &data_[size_++];
  }

  constexpr Status pop_back() {
    if (size_ == 0) return Status::kEmpty;
    --size_;
    return Status::kOk;
  }

  // Shrinks to n elements (n <= size()); growing is rejected so no element is ever uninitialised.
  constexpr Status resize_down(std::size_t n) {
    if (n > size_) return Status::kInvalidArgument;
    size_ = n;
    return Status::kOk;
  }

  constexpr void clear() { size_ = 0; }

  // Unchecked in release (asserted in debug), as in the standard containers.
  constexpr T& operator[](std::size_t i) {
    assert(i < size_);
    return data_[i];
  }
  constexpr const T& operator[](std::size_t i) const {
    assert(i < size_);
    return data_[i];
  }
  // Checked access: nullptr when out of range.
  constexpr T* at(std::size_t i) { return i < size_ ? &data_[i] : nullptr; }
  constexpr const T* at(std::size_t i) const { return i < size_ ? &data_[i] : nullptr; }

  constexpr T* begin() { return data_.data(); }
  constexpr T* end() { return data_.data() + size_; }
  constexpr const T* begin() const { return data_.data(); }
  constexpr const T* end() const { return data_.data() + size_; }
  constexpr T* data() { return data_.data(); }
  constexpr const T* data() const { return data_.data(); }

 private:
  std::array<T, Capacity> data_{};
  std::size_t size_ = 0;
  std::uint64_t overflows_ = 0;
};

}  // namespace aware
