// The one multi-row GEMV every int8 kernel runs (internal to int8_kernels*.cpp): four rows per pass,
// so that each loaded input vector serves four rows, then the remaining rows one at a time. An
// instruction set supplies the accumulator, its column step, how the input is loaded, one row's
// multiply-accumulate and the final sum; each is compiled in its own file with its target flags.
#pragma once

#include <cstddef>
#include <cstdint>

namespace aware::tasks::policy::detail {

template <class Isa, int Rows, class X>
inline void gemv_block(const std::int8_t* w, int r, int cols, const X* x, const std::int32_t* row_sums,
                       std::int32_t* acc) {
  typename Isa::Acc s[Rows];
  for (int i = 0; i < Rows; ++i) s[i] = Isa::zero();
  const std::int8_t* w0 = w + static_cast<std::ptrdiff_t>(r) * cols;
  for (int c = 0; c < cols; c += Isa::kStep) {
    const auto xv = Isa::load_x(x + c);
    for (int i = 0; i < Rows; ++i) s[i] = Isa::mac(s[i], xv, w0 + static_cast<std::ptrdiff_t>(i) * cols + c);
  }
  for (int i = 0; i < Rows; ++i) acc[r + i] = Isa::finish(s[i], row_sums, r + i);
}

template <class Isa, class X>
inline void gemv_rows(const std::int8_t* w, int rows, int cols, const X* x, const std::int32_t* row_sums,
                      std::int32_t* acc) {
  int r = 0;
  for (; r + 4 <= rows; r += 4) gemv_block<Isa, 4>(w, r, cols, x, row_sums, acc);
  for (; r < rows; ++r) gemv_block<Isa, 1>(w, r, cols, x, row_sums, acc);
}

// The plain loop: the reference the vector kernels must equal.
template <class X>
inline void gemv_scalar(const std::int8_t* w, int rows, int cols, const X* x, std::int32_t* acc) {
  for (int r = 0; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    std::int32_t s = 0;
    for (int c = 0; c < cols; ++c) s += static_cast<std::int32_t>(wr[c]) * static_cast<std::int32_t>(x[c]);
    acc[r] = s;
  }
}

// Entry points of the per-instruction-set files (x86-64 only).
void gemv_s8_avx2(const std::int8_t* w, int rows, int cols, const std::int8_t* x, std::int32_t* acc);
void gemv_s16s8_avx2(const std::int8_t* w, int rows, int cols, const std::int16_t* x, std::int32_t* acc);
void gemv_s8_vnni(const std::int8_t* w, const std::int32_t* row_sums, int rows, int cols, const std::int8_t* x,
                  std::int32_t* acc);
void gemv_s16s8_vnni(const std::int8_t* w, int rows, int cols, const std::int16_t* x, std::int32_t* acc);

}  // namespace aware::tasks::policy::detail
