// ScanBlock::carry_wide, the carried block's AVX-512 pass (panorama_impl.hpp decides whether the
// build targets it: AWARE_SCANBLOCK_AVX512).
#pragma once

namespace aware::tasks {

#if defined(AWARE_SCANBLOCK_AVX512)
template <std::size_t Capacity, std::size_t MaxScan>
std::size_t ScanBlock<Capacity, MaxScan>::carry_wide(const Buffer& src, Buffer& dst, const Vec3f& c, float rmin2,
                                                     float rmax2, float inv_voxel, std::size_t* out_io,
                                                     std::size_t* merged_io) const {
  // 16 points per step: range-tested, keyed, their voxels looked up with two gathers per 8 keys
  // (the first two probes; a longer chain goes to the scalar lookup), and the kept ones compressed
  // into the output. Only whole batches while a batch's worth of room is left: the caller's scalar
  // loop does the rest with the same operations, so both paths give the same block.
  std::size_t out = *out_io, merged = *merged_io, base = 0;
  const __m512 cx = _mm512_set1_ps(c(0)), cy = _mm512_set1_ps(c(1)), cz = _mm512_set1_ps(c(2));
  const __m512 lo = _mm512_set1_ps(rmin2), hi = _mm512_set1_ps(rmax2), inv = _mm512_set1_ps(inv_voxel);
  const __m512 qmin = _mm512_set1_ps(-1048576.0f), qmax = _mm512_set1_ps(1048575.0f);
  const __m512i qoff = _mm512_set1_epi32(1048576);
  const __m128i age_limit = _mm_set1_epi8(static_cast<char>(std::min(cfg_.max_scans, 255)));
  const __m512i golden = _mm512_set1_epi64(static_cast<long long>(0x9E3779B97F4A7C15ull));
  const __m512i slot_mask = _mm512_set1_epi64(static_cast<long long>(kSlots - 1));
  const __m512i one = _mm512_set1_epi64(1), top = _mm512_set1_epi64(static_cast<long long>(1ull << 63));
  const auto* table = reinterpret_cast<const long long*>(slots_.data());
  // voxel_keys' quantisation: floor, clamp, offset.
  const auto quant = [&](__m512 v) {
    const __m512 f = _mm512_roundscale_ps(_mm512_mul_ps(v, inv), _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
    return _mm512_add_epi32(_mm512_cvttps_epi32(_mm512_min_ps(_mm512_max_ps(f, qmin), qmax)), qoff);
  };
  const auto key8 = [&](__m256i ix, __m256i iy, __m256i iz) {
    return _mm512_or_si512(_mm512_or_si512(top, _mm512_slli_epi64(_mm512_cvtepu32_epi64(ix), 42)),
                           _mm512_or_si512(_mm512_slli_epi64(_mm512_cvtepu32_epi64(iy), 21), _mm512_cvtepu32_epi64(iz)));
  };
  const auto taken8 = [&](__m512i k) -> unsigned {
    const __m512i s0 = _mm512_srli_epi64(_mm512_mullo_epi64(k, golden), 64 - kSlotBits);  // = slot_of
    const __m512i s1 = _mm512_and_si512(_mm512_add_epi64(s0, one), slot_mask);
    const __m512i v0 = _mm512_i64gather_epi64(s0, table, 8);
    const __m512i v1 = _mm512_i64gather_epi64(s1, table, 8);
    unsigned t = _mm512_cmpeq_epi64_mask(v0, k) | _mm512_cmpeq_epi64_mask(v1, k);
    unsigned chain = _mm512_test_epi64_mask(v0, v0) & _mm512_test_epi64_mask(v1, v1) & ~t & 0xffu;
    if (chain != 0) {
      alignas(64) std::uint64_t keys[8];
      _mm512_store_si512(keys, k);
      while (chain != 0) {
        const int l = __builtin_ctz(chain);
        chain &= chain - 1;
        if (contains(keys[l], (slot_of(keys[l]) + 2) & (kSlots - 1))) t |= 1u << l;
      }
    }
    return t;
  };
  for (; base + kBatch <= size_ && out + kBatch <= Capacity; base += kBatch) {
    for (int g = 0; g < kBatch; g += 16) {
      const std::size_t i = base + static_cast<std::size_t>(g);
      const __m512 x = _mm512_loadu_ps(src.x.data() + i), y = _mm512_loadu_ps(src.y.data() + i),
                   z = _mm512_loadu_ps(src.z.data() + i);
      // Range from the body: the operations of panorama_detail::row_dot in the scalar loop.
      const __m512 dx = _mm512_sub_ps(x, cx), dy = _mm512_sub_ps(y, cy), dz = _mm512_sub_ps(z, cz);
      const __m512 r2 = _mm512_fmadd_ps(dz, dz, _mm512_fmadd_ps(dx, dx, _mm512_mul_ps(dy, dy)));
      const __m128i age1 = _mm_add_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(src.age.data() + i)),
                                        _mm_set1_epi8(1));
      const unsigned keep = _mm_cmplt_epu8_mask(age1, age_limit) & _mm512_cmp_ps_mask(r2, lo, _CMP_GE_OQ) &
                            _mm512_cmp_ps_mask(r2, hi, _CMP_LE_OQ);
      const __m512i ix = quant(x), iy = quant(y), iz = quant(z);
      const unsigned hit =
          taken8(key8(_mm512_castsi512_si256(ix), _mm512_castsi512_si256(iy), _mm512_castsi512_si256(iz))) |
          (taken8(key8(_mm512_extracti64x4_epi64(ix, 1), _mm512_extracti64x4_epi64(iy, 1),
                       _mm512_extracti64x4_epi64(iz, 1)))
           << 8);
      const auto kept = static_cast<__mmask16>(keep & ~hit);
      merged += static_cast<std::size_t>(__builtin_popcount(keep & hit));
      // Compressed in registers, then stored whole (room for 16 is left): the stores past the
      // kept points are overwritten by the next step or lie beyond the block's size.
      _mm512_storeu_ps(dst.x.data() + out, _mm512_maskz_compress_ps(kept, x));
      _mm512_storeu_ps(dst.y.data() + out, _mm512_maskz_compress_ps(kept, y));
      _mm512_storeu_ps(dst.z.data() + out, _mm512_maskz_compress_ps(kept, z));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(dst.age.data() + out), _mm_maskz_compress_epi8(kept, age1));
      out += static_cast<std::size_t>(__builtin_popcount(kept));
    }
  }
  *out_io = out;
  *merged_io = merged;
  return base;
}
#endif

}  // namespace aware::tasks
