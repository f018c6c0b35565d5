// Vector kernel of the production Gibbs sampler, compiled once per SIMD target by Google
// Highway (foreach_target.h) and chosen at run time for the CPU it runs on (HWY_DYNAMIC_DISPATCH):
// SSE4 / AVX2 / AVX-512 on x86, NEON / SVE on the robot's ARM computer, one source.
//
// One lane = one site of the plane being updated. Per lane, for the labels l = Street, Rough,
// Obstacle (thesis eq. 4.3-4.5, Potts delta of eq. 2.37):
//   S_l = beta * (axis neighbours with label l) + beta_diag * (diagonal neighbours with l)
//   E_l = W - 2 S_l + U_l,  W = sum of all neighbour weights (same for every l, cancels)
//   p_l = exp(-(E_l - E_min) / T) = 2^(y_l - y_max),  y_l = (2 S_l - U_l) log2(e) / T
// and the new label is drawn by one uniform u: the first l with u * sum(p) < p_0 + .. + p_l,
// the same rule as the scalar samplers. u comes from counter_uniform() of random.hpp, computed
// lane by lane from the cell index, so the result depends on neither lane count nor thread.
//
// Frozen shortcut: once the temperature is low, most sites have one label so much likelier
// than the others (log2 gap >= kFrozenGapLog2) that the draw gives that label for every u
// counter_uniform() can return. Where all active lanes of a vector are such sites, the kernel
// writes the most likely labels without the exponentials and the random numbers: exactly the
// labels the full draw would give, at a fraction of the cost (most of the later sweeps).
// A row found all frozen is skipped at its next update when no neighbour row changed since and
// the schedule does not heat up: its gaps can only have grown (PlaneRow).
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "mrf/production_kernel.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep

#include "hwy/highway.h"
#include "mrf/production_kernel.hpp"

HWY_BEFORE_NAMESPACE();
namespace terraind::mrf::detail {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Rows of the 8 neighbours of the sites in padded row r of plane `plane`, with the column
// offset of the neighbour relative to the site's own padded column.
struct NeighbourRows {
  const std::uint32_t* west;
  const std::uint32_t* east;
  const std::uint32_t* south;  // dy = -1
  const std::uint32_t* north;  // dy = +1
  const std::uint32_t* diag_south;
  const std::uint32_t* diag_north;
  std::ptrdiff_t off_west;
  std::ptrdiff_t off_east;
};

// The planes holding a plane's neighbours, and the row offsets of its south / north ones.
struct PlaneNeighbours {
  int horizontal, vertical, diagonal;
  int off_south, off_north;
};

HWY_INLINE PlaneNeighbours plane_neighbours(int plane) {
  const int px = plane & 1;
  const int py = plane >> 1;
  // Cell 2x + px + dx lies in plane column x + (px + dx - qx) / 2 with qx = (px + dx) mod 2.
  return {(1 - px) + 2 * py, px + 2 * (1 - py), (1 - px) + 2 * (1 - py), py == 0 ? -1 : 0, py == 0 ? 0 : 1};
}

HWY_INLINE NeighbourRows neighbour_rows(const PlaneSet& ps, int plane, int r) {
  const int px = plane & 1;
  const PlaneNeighbours pn = plane_neighbours(plane);
  NeighbourRows n{};
  n.west = ps.codes_row(pn.horizontal, r);
  n.east = n.west;
  n.south = ps.codes_row(pn.vertical, r + pn.off_south);
  n.north = ps.codes_row(pn.vertical, r + pn.off_north);
  n.diag_south = ps.codes_row(pn.diagonal, r + pn.off_south);
  n.diag_north = ps.codes_row(pn.diagonal, r + pn.off_north);
  n.off_west = px == 0 ? -1 : 0;
  n.off_east = px == 0 ? 0 : 1;
  return n;
}

// S_l of the header comment for the lanes starting at padded column xp.
template <class DF>
HWY_INLINE void neighbour_sums(DF df, const NeighbourRows& n, std::ptrdiff_t xp,
                               hn::Vec<DF> beta, hn::Vec<DF> beta_diag, hn::Vec<DF>& s0,
                               hn::Vec<DF>& s1, hn::Vec<DF>& s2) {
  const hn::RebindToUnsigned<DF> du;
  const hn::RebindToSigned<DF> di;
  const std::ptrdiff_t w = xp + n.off_west;
  const std::ptrdiff_t e = xp + n.off_east;
  const auto axis = hn::Add(hn::Add(hn::LoadU(du, n.west + w), hn::LoadU(du, n.east + e)),
                            hn::Add(hn::LoadU(du, n.south + xp), hn::LoadU(du, n.north + xp)));
  const auto diag =
      hn::Add(hn::Add(hn::LoadU(du, n.diag_south + w), hn::LoadU(du, n.diag_south + e)),
              hn::Add(hn::LoadU(du, n.diag_north + w), hn::LoadU(du, n.diag_north + e)));
  const auto byte = hn::Set(du, 0xFFU);
  const auto count = [&](auto v) { return hn::ConvertTo(df, hn::BitCast(di, v)); };
  const auto a0 = count(hn::And(axis, byte));
  const auto a1 = count(hn::And(hn::ShiftRight<8>(axis), byte));
  const auto a2 = count(hn::ShiftRight<16>(axis));  // byte 3 is always 0 (counts <= 4)
  const auto d0 = count(hn::And(diag, byte));
  const auto d1 = count(hn::And(hn::ShiftRight<8>(diag), byte));
  const auto d2 = count(hn::ShiftRight<16>(diag));
  s0 = hn::MulAdd(a0, beta, hn::Mul(d0, beta_diag));
  s1 = hn::MulAdd(a1, beta, hn::Mul(d1, beta_diag));
  s2 = hn::MulAdd(a2, beta, hn::Mul(d2, beta_diag));
}

// With a trail prior (energy.hpp, eq. 6.6): Q_l = sum_j w_j [l_j == l] I_j for Street and
// Rough, the neighbours' prior values weighted like S_l.
struct NeighbourPriorRows {
  const float* west;
  const float* south;
  const float* north;
  const float* diag_south;
  const float* diag_north;
};

HWY_INLINE NeighbourPriorRows neighbour_prior_rows(const PlaneSet& ps, int plane, int r) {
  const PlaneNeighbours pn = plane_neighbours(plane);
  return {ps.prior_row(pn.horizontal, r), ps.prior_row(pn.vertical, r + pn.off_south),
          ps.prior_row(pn.vertical, r + pn.off_north), ps.prior_row(pn.diagonal, r + pn.off_south),
          ps.prior_row(pn.diagonal, r + pn.off_north)};
}

template <class DF>
HWY_INLINE void neighbour_prior_sums(DF df, const NeighbourRows& n, const NeighbourPriorRows& p,
                                     std::ptrdiff_t xp, hn::Vec<DF> beta, hn::Vec<DF> beta_diag,
                                     hn::Vec<DF>& q0, hn::Vec<DF>& q1) {
  const hn::RebindToUnsigned<DF> du;
  const hn::RebindToSigned<DF> di;
  const auto byte = hn::Set(du, 0xFFU);
  const std::ptrdiff_t w = xp + n.off_west;
  const std::ptrdiff_t e = xp + n.off_east;
  auto acc = hn::Zero(df);
  auto acc_a0 = acc, acc_a1 = acc, acc_d0 = acc, acc_d1 = acc;
  const auto add = [&](const std::uint32_t* codes, const float* prior, std::ptrdiff_t at, hn::Vec<DF>& s0,
                       hn::Vec<DF>& s1) {
    const auto code = hn::LoadU(du, codes + at);
    const auto value = hn::LoadU(df, prior + at);
    const auto street = hn::ConvertTo(df, hn::BitCast(di, hn::And(code, byte)));
    const auto rough = hn::ConvertTo(df, hn::BitCast(di, hn::And(hn::ShiftRight<8>(code), byte)));
    s0 = hn::MulAdd(street, value, s0);
    s1 = hn::MulAdd(rough, value, s1);
  };
  add(n.west, p.west, w, acc_a0, acc_a1);
  add(n.east, p.west, e, acc_a0, acc_a1);
  add(n.south, p.south, xp, acc_a0, acc_a1);
  add(n.north, p.north, xp, acc_a0, acc_a1);
  add(n.diag_south, p.diag_south, w, acc_d0, acc_d1);
  add(n.diag_south, p.diag_south, e, acc_d0, acc_d1);
  add(n.diag_north, p.diag_north, w, acc_d0, acc_d1);
  add(n.diag_north, p.diag_north, e, acc_d0, acc_d1);
  q0 = hn::MulAdd(acc_a0, beta, hn::Mul(acc_d0, beta_diag));
  q1 = hn::MulAdd(acc_a1, beta, hn::Mul(acc_d1, beta_diag));
}

// -E_l / T in log2 units for Street and Rough with the trail prior (relative, as x_l):
//   x0 = ((2 + I_i / 2) S_0 + Q_0 / 2 - U_0) log2(e) / T
//   x1 = ((2 - I_i / 2) S_1 - Q_1 / 2 - U_1) log2(e) / T
template <class DF>
HWY_INLINE void prior_terms(DF df, hn::Vec<DF> own, hn::Vec<DF> s0, hn::Vec<DF> s1, hn::Vec<DF> q0,
                            hn::Vec<DF> q1, hn::Vec<DF>& e0, hn::Vec<DF>& e1) {
  const auto half = hn::Set(df, 0.5F);
  const auto two = hn::Set(df, 2.0F);
  const auto half_own = hn::Mul(own, half);
  e0 = hn::MulAdd(s0, hn::Add(two, half_own), hn::Mul(q0, half));
  e1 = hn::NegMulAdd(q1, half, hn::Mul(s1, hn::Sub(two, half_own)));
}

// 2^y for y <= 0, relative error below 2e-7 (the polynomial of Cephes' exp2f on [-1/2, 1/2]
// after y = n + f with n integer). Below 2^-126 the result is 2^-126 instead of smaller: the
// largest of the three weights is 1, so that changes no probability measurably.
template <class DF>
HWY_INLINE hn::Vec<DF> exp2_nonpositive(DF df, hn::Vec<DF> y) {
  const hn::RebindToSigned<DF> di;
  y = hn::Max(y, hn::Set(df, -126.0F));
  const auto n = hn::Round(y);
  const auto f = hn::Sub(y, n);
  auto p = hn::Set(df, 1.535336188319500e-4F);
  p = hn::MulAdd(p, f, hn::Set(df, 1.339887440266574e-3F));
  p = hn::MulAdd(p, f, hn::Set(df, 9.618437357674640e-3F));
  p = hn::MulAdd(p, f, hn::Set(df, 5.550332471162809e-2F));
  p = hn::MulAdd(p, f, hn::Set(df, 2.402264791363012e-1F));
  p = hn::MulAdd(p, f, hn::Set(df, 6.931472028550421e-1F));
  p = hn::MulAdd(p, f, hn::Set(df, 1.0F));
  const auto scale =
      hn::BitCast(df, hn::ShiftLeft<23>(hn::Add(hn::ConvertTo(di, n), hn::Set(di, 127))));
  return hn::Mul(p, scale);
}

template <class DU>
HWY_INLINE hn::Vec<DU> hash32(DU du, hn::Vec<DU> x) {
  x = hn::Xor(x, hn::ShiftRight<16>(x));
  x = hn::Mul(x, hn::Set(du, 0x7FEB352DU));
  x = hn::Xor(x, hn::ShiftRight<15>(x));
  x = hn::Mul(x, hn::Set(du, 0x846CA68BU));
  return hn::Xor(x, hn::ShiftRight<16>(x));
}

SweepCounts SweepPlaneRows(const PlaneSet& ps, int plane, int row_begin, int row_end,
                           const SweepParams& params) {
  const hn::ScalableTag<float> df;
  const hn::RebindToUnsigned<decltype(df)> du;
  const hn::RebindToSigned<decltype(df)> di;
  const auto lanes = static_cast<std::ptrdiff_t>(hn::Lanes(df));
  const int px = plane & 1;
  const int py = plane >> 1;

  const auto beta = hn::Set(df, params.beta);
  const auto beta_diag = hn::Set(df, params.beta_diag);
  constexpr float kLog2e = 1.44269504088896341F;
  const auto inv_t = hn::Set(df, kLog2e * params.inv_temperature);
  const auto two_inv_t = hn::Set(df, 2.0F * kLog2e * params.inv_temperature);
  const auto key1 = hn::Set(du, params.key1);
  const auto key2 = hn::Set(du, params.key2);
  const auto lane_cells = hn::Mul(hn::Iota(du, 0), hn::Set(du, 2U));  // plane column step = 2 cells
  const auto to_unit = hn::Set(df, 0x1.0p-23F);
  const auto half_unit = hn::Set(df, 0x1.0p-24F);
  const auto frozen_gap = hn::Set(df, kFrozenGapLog2);
  const bool shortcut = params.frozen_shortcut;
  const auto code0 = hn::Set(du, kCodeStreet);
  const auto code1 = hn::Set(du, kCodeRough);
  const auto code2 = hn::Set(du, kCodeObstacle);
  const auto zero = hn::Zero(du);

  std::size_t changes = 0;
  std::size_t frozen = 0;
  // Rows of the other planes that hold the neighbours of padded row r (see neighbour_rows).
  const PlaneNeighbours pn = plane_neighbours(plane);
  const int horizontal = pn.horizontal, vertical = pn.vertical, diagonal = pn.diagonal;
  const int off_south = pn.off_south, off_north = pn.off_north;
  const auto at = [&ps](int p, int row) { return p * ps.span_stride + row; };
  for (int y = row_begin; y < row_end; ++y) {
    const int r = y + 1;
    const std::ptrdiff_t own = at(plane, r);
    PlaneRow& row = ps.rows[own];
    if (shortcut && params.never_heats && row.frozen) {
      const std::uint32_t since = row.updated;
      if (ps.rows[at(horizontal, r)].changed < since &&
          ps.rows[at(vertical, r + off_south)].changed < since &&
          ps.rows[at(vertical, r + off_north)].changed < since &&
          ps.rows[at(diagonal, r + off_south)].changed < since &&
          ps.rows[at(diagonal, r + off_north)].changed < since) {
        row.updated = params.phase;
        frozen += static_cast<std::size_t>(row.cells);
        continue;
      }
    }
    const std::size_t changes_before = changes;
    const std::size_t frozen_before = frozen;
    const NeighbourRows n = neighbour_rows(ps, plane, r);
    const bool with_prior = ps.prior != nullptr;
    NeighbourPriorRows np{};
    const float* own_prior = nullptr;
    if (with_prior) {
      np = neighbour_prior_rows(ps, plane, r);
      own_prior = ps.prior_row(plane, r);
    }
    std::uint32_t* cur = ps.codes_row(plane, r);
    const std::uint32_t* act = ps.active_row(plane, r);
    const float* u0 = ps.unary_row(plane, 0, r);
    const float* u1 = ps.unary_row(plane, 1, r);
    const float* u2 = ps.unary_row(plane, 2, r);
    // Cell index of plane column 0 of this row: the counter of the random numbers.
    const auto row_cell = static_cast<std::uint32_t>((2 * y + py) * ps.width + px);
    const std::ptrdiff_t span_begin = ps.span_begin[plane * ps.span_stride + r];
    const std::ptrdiff_t span_end = ps.span_end[plane * ps.span_stride + r];
    for (std::ptrdiff_t xp = span_begin; xp < span_end; xp += lanes) {
      const auto mask = hn::LoadU(du, act + xp);
      if (hn::AllFalse(du, hn::Ne(mask, zero))) continue;  // only Fixed cells here
      hn::Vec<decltype(df)> s0, s1, s2;
      neighbour_sums(df, n, xp, beta, beta_diag, s0, s1, s2);
      hn::Vec<decltype(df)> x0, x1;
      if (with_prior) {
        hn::Vec<decltype(df)> q0, q1, e0, e1;
        neighbour_prior_sums(df, n, np, xp, beta, beta_diag, q0, q1);
        prior_terms(df, hn::LoadU(df, own_prior + xp), s0, s1, q0, q1, e0, e1);
        x0 = hn::NegMulAdd(hn::LoadU(df, u0 + xp), inv_t, hn::Mul(e0, inv_t));
        x1 = hn::NegMulAdd(hn::LoadU(df, u1 + xp), inv_t, hn::Mul(e1, inv_t));
      } else {
        x0 = hn::NegMulAdd(hn::LoadU(df, u0 + xp), inv_t, hn::Mul(s0, two_inv_t));
        x1 = hn::NegMulAdd(hn::LoadU(df, u1 + xp), inv_t, hn::Mul(s1, two_inv_t));
      }
      const auto x2 = hn::NegMulAdd(hn::LoadU(df, u2 + xp), inv_t, hn::Mul(s2, two_inv_t));
      const auto xmax = hn::Max(hn::Max(x0, x1), x2);
      const auto old = hn::LoadU(du, cur + xp);
      const auto active = hn::Ne(mask, zero);
      if (shortcut) {
        const auto second = hn::Max(hn::Min(x0, x1), hn::Min(hn::Max(x0, x1), x2));
        const auto sure = hn::Ge(hn::Sub(xmax, second), frozen_gap);
        if (hn::AllTrue(du, hn::Or(hn::RebindMask(du, sure), hn::Not(active)))) {
          const auto likeliest = hn::IfThenElse(
              hn::RebindMask(du, hn::Eq(x0, xmax)), code0,
              hn::IfThenElse(hn::RebindMask(du, hn::Eq(x1, xmax)), code1, code2));
          const auto next = hn::Or(hn::And(mask, likeliest), hn::AndNot(mask, old));
          changes += hn::CountTrue(du, hn::Ne(next, old));
          frozen += hn::CountTrue(du, active);
          hn::StoreU(next, du, cur + xp);
          continue;
        }
      }
      const auto p0 = exp2_nonpositive(df, hn::Sub(x0, xmax));
      const auto p1 = exp2_nonpositive(df, hn::Sub(x1, xmax));
      const auto p2 = exp2_nonpositive(df, hn::Sub(x2, xmax));
      const auto p01 = hn::Add(p0, p1);

      const auto cell = hn::Add(
          hn::Set(du, row_cell + 2U * static_cast<std::uint32_t>(xp - 1)), lane_cells);
      const auto bits = hash32(du, hn::Add(hash32(du, hn::Xor(cell, key1)), key2));
      const auto u = hn::MulAdd(hn::ConvertTo(df, hn::BitCast(di, hn::ShiftRight<9>(bits))),
                                to_unit, half_unit);
      const auto t = hn::Mul(u, hn::Add(p01, p2));
      const auto drawn =
          hn::IfThenElse(hn::RebindMask(du, hn::Lt(t, p0)), code0,
                         hn::IfThenElse(hn::RebindMask(du, hn::Lt(t, p01)), code1, code2));
      const auto next = hn::Or(hn::And(mask, drawn), hn::AndNot(mask, old));
      changes += hn::CountTrue(du, hn::Ne(next, old));
      hn::StoreU(next, du, cur + xp);
    }
    row.updated = params.phase;
    row.frozen = frozen - frozen_before == static_cast<std::size_t>(row.cells);
    if (changes != changes_before) row.changed = params.phase;
  }
  return SweepCounts{static_cast<int>(changes), static_cast<int>(frozen)};
}

void PlaneEnergies(const PlaneSet& ps, int plane, int row_begin, int row_end, float beta_f,
                   float beta_diag_f, float* out) {
  const hn::ScalableTag<float> df;
  const auto lanes = static_cast<std::ptrdiff_t>(hn::Lanes(df));
  const int px = plane & 1;
  const std::ptrdiff_t plane_width = ps.plane_width[px];
  const auto beta = hn::Set(df, beta_f);
  const auto beta_diag = hn::Set(df, beta_diag_f);
  for (int y = row_begin; y < row_end; ++y) {
    const int r = y + 1;
    const NeighbourRows n = neighbour_rows(ps, plane, r);
    for (std::ptrdiff_t xp = 1; xp <= plane_width; xp += lanes) {
      hn::Vec<decltype(df)> s[3];
      neighbour_sums(df, n, xp, beta, beta_diag, s[0], s[1], s[2]);
      hn::Vec<decltype(df)> e[3] = {hn::Mul(s[0], hn::Set(df, 2.0F)), hn::Mul(s[1], hn::Set(df, 2.0F)),
                                    hn::Mul(s[2], hn::Set(df, 2.0F))};
      if (ps.prior != nullptr) {
        hn::Vec<decltype(df)> q0, q1;
        neighbour_prior_sums(df, n, neighbour_prior_rows(ps, plane, r), xp, beta, beta_diag, q0, q1);
        prior_terms(df, hn::LoadU(df, ps.prior_row(plane, r) + xp), s[0], s[1], q0, q1, e[0], e[1]);
      }
      for (int li = 0; li < 3; ++li) {
        const std::ptrdiff_t at = (plane * 3 + li) * ps.plane_size + r * ps.stride + xp;
        hn::StoreU(hn::Sub(hn::LoadU(df, ps.unary_row(plane, li, r) + xp), e[li]), df, out + at);
      }
    }
  }
}

const char* TargetName() { return hwy::TargetName(HWY_TARGET); }
int Lanes() { return static_cast<int>(hn::Lanes(hn::ScalableTag<float>())); }

}  // namespace HWY_NAMESPACE
}  // namespace terraind::mrf::detail
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace terraind::mrf::detail {

HWY_EXPORT(SweepPlaneRows);
HWY_EXPORT(PlaneEnergies);
HWY_EXPORT(TargetName);
HWY_EXPORT(Lanes);

SweepCounts sweep_plane_rows(const PlaneSet& planes, int plane, int row_begin, int row_end,
                             const SweepParams& params) {
  return HWY_DYNAMIC_DISPATCH(SweepPlaneRows)(planes, plane, row_begin, row_end, params);
}

void plane_energies(const PlaneSet& planes, int plane, int row_begin, int row_end, float beta,
                    float beta_diag, float* out) {
  HWY_DYNAMIC_DISPATCH(PlaneEnergies)(planes, plane, row_begin, row_end, beta, beta_diag, out);
}

const char* kernel_target_name() { return HWY_DYNAMIC_DISPATCH(TargetName)(); }
int kernel_lanes() { return HWY_DYNAMIC_DISPATCH(Lanes)(); }

}  // namespace terraind::mrf::detail
#endif
