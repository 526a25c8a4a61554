// Joint limits as constraints of the step: saturation in the null space (SNS)
// (clik_pin/reference/sns.py; the box is clik_pin/saturation.py).
//
// A step θ[k+1] = θ[k] ⊕ T_s·ψ (update law 11) keeps every bounded joint inside its limits and
// below its speed limit when each velocity the law hands to the update lies in the box
//   θ̇_min,i = max(−θ̇_max,i, (θ_min,i − θ_i[k])/T_s),  θ̇_max,i = min(θ̇_max,i, (θ_max,i − θ_i[k])/T_s),
// fixed for the whole step: ψ = (1−ϑ)Δθ[k] + ϑΔθ[k+1] is then in the box too, at every
// fixed-point iterate (eq. 15) and every Newton iterate. `saturate` finds such a velocity for the
// law's task vector t (eq. 8) by Flacco, De Luca and Khatib's SNS (IEEE T-RO 31(3), 2015,
// Algorithm 1), scaling the task (Algorithm 2) when no joint set can follow it.
#pragma once

#include "clik_core/inverse.hpp"

namespace clik {

// A velocity counts as outside its box beyond this relative slack (round-off of the solve).
constexpr double BOX_SLACK = 1e-12;  // [-], relative to max(1, |bound|)

using Mask = Eigen::Array<bool, Eigen::Dynamic, 1>;

// One saturated velocity (saturation.Saturation).
struct Saturation {
  Vector velocity;  // Δθ inside the box, (nv,) [rad/s or m/s]
  Mask saturated;   // tangent coordinates held at a bound (removed from J), (nv,)
  double scale = 1.0;  // task scale s ∈ [0, 1]
  int critical = -1;   // with s < 1, the coordinate whose bound set s
  int level = -1;      // with a stack's priorities, the level scaled by s (lowest_level_first); −1: none

  // The scale of each of `levels` priority levels (Saturation.level_scales): 1 above the scaled
  // level, s on it, 0 below; s on every level when no level was singled out.
  Vector level_scales(Eigen::Index levels) const {
    if (level < 0) return Vector::Constant(levels, scale);
    Vector out = Vector::Zero(levels);
    out.head(level).setOnes();
    out[level] = scale;
    return out;
  }

  // The coordinates the limits acted on: the held ones and the critical one (Saturation.limiting).
  Mask limiting() const {
    Mask out = saturated;
    if (critical >= 0) out[critical] = true;
    return out;
  }
};

// The position and speed limits of a model per tangent coordinate (saturation.VelocityBounds):
// built on the Python side, which owns the rules of which joints are bounded.
struct VelocityBounds {
  std::vector<Eigen::Index> q_index, v_index;  // configuration and tangent index of each bounded coordinate
  Vector lower, upper;                         // θ_min, θ_max of each of them, (b,)
  Vector max_speed;                            // |θ̇_i| limit, inf where none, (nv,)

  // The velocity box of a step from θ[k], (nv,) each [rad/s] (VelocityBounds.box).
  void box(const Vector& q_k, double dt, Vector& low, Vector& high) const {
    low = -max_speed;
    high = max_speed;
    for (std::size_t b = 0; b < q_index.size(); ++b) {
      const double q = q_k[q_index[b]];
      const Eigen::Index v = v_index[b];
      low[v] = std::max(low[v], std::min((lower[b] - q) / dt, 0.0));
      high[v] = std::min(high[v], std::max((upper[b] - q) / dt, 0.0));
    }
  }

  // How far q is outside the position limits, max over coordinates (0 inside) [rad or m].
  double violation(const Vector& q) const {
    double out = 0.0;
    for (std::size_t b = 0; b < q_index.size(); ++b) {
      const double value = q[q_index[b]];
      out = std::max(out, std::max(lower[b] - value, value - upper[b]));
    }
    return out;
  }

  // q with its bounded coordinates clipped into the limits.
  void clip(Vector& q) const {
    for (std::size_t b = 0; b < q_index.size(); ++b)
      q[q_index[b]] = std::min(std::max(q[q_index[b]], lower[b]), upper[b]);
  }
};

// x clipped into [lower, upper] entrywise, NaN staying NaN (np.clip).
inline Vector clip(const Vector& x, const Vector& lower, const Vector& upper) {
  Vector out(x.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) out[i] = std::min(std::max(x[i], lower[i]), upper[i]);
  return out;
}

// Coordinates of `velocity` outside [lower, upper] beyond round-off (saturation._outside).
inline Mask outside_box(const Vector& velocity, const Vector& lower, const Vector& upper) {
  Mask out(velocity.size());
  for (Eigen::Index i = 0; i < velocity.size(); ++i) {
    const double slack_low = BOX_SLACK * std::max(1.0, std::abs(lower[i]));
    const double slack_high = BOX_SLACK * std::max(1.0, std::abs(upper[i]));
    out[i] = velocity[i] < lower[i] - slack_low || velocity[i] > upper[i] + slack_high;
  }
  return out;
}

// The largest s ∈ [0, 1] with lower ≤ s·a + b ≤ upper on the free coordinates, and the most
// critical coordinate (−1 if none bounds s): Flacco et al. 2015, Algorithm 2 (saturation.task_scale).
inline std::pair<double, int> task_scale(const Vector& a, const Vector& b, const Vector& lower, const Vector& upper,
                                         const Mask& free) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  double s_max = inf, s_min = -inf;
  int critical = -1;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    if (!free[i]) continue;
    const double low = lower[i] - b[i], high = upper[i] - b[i];
    double up, down;
    if (a[i] > 0.0) {
      up = high / a[i];
      down = low / a[i];
    } else if (a[i] < 0.0) {
      up = low / a[i];
      down = high / a[i];
    } else if (low <= 0.0 && 0.0 <= high) {
      up = inf;
      down = -inf;
    } else {
      up = -inf;
      down = inf;
    }
    if (up < s_max) {
      s_max = up;
      critical = static_cast<int>(i);
    }
    if (down > s_min) s_min = down;
  }
  if (s_min > s_max || s_max < 0.0 || s_min > 1.0) return {0.0, critical};
  return {1.0 < s_max ? 1.0 : s_max, critical};
}

// J restricted to the columns where `keep` is true, (m, count).
inline Matrix columns_of(const Matrix& jacobian, const Mask& keep) {
  Matrix out(jacobian.rows(), keep.count());
  Eigen::Index column = 0;
  for (Eigen::Index i = 0; i < keep.size(); ++i)
    if (keep[i]) out.col(column++) = jacobian.col(i);
  return out;
}

// out[i] += part[j] for the j-th coordinate where `keep` is true.
inline void add_on(Vector& out, const Mask& keep, const Vector& part) {
  Eigen::Index column = 0;
  for (Eigen::Index i = 0; i < keep.size(); ++i)
    if (keep[i]) out[i] += part[column++];
}

// With a task stack's priorities, the fallback of `saturate` for the held joints `free`/`held`:
// the lowest level scaled first (saturation._lowest_level_first). For p = L, L−1, …, 1 the levels
// above p are kept whole, those below p dropped, and level p scaled by the largest s for which
// Δθ = Δθ_S + J_F#(t_{<p} + s·t_p − J·Δθ_S) stays in the box; the first p whose s = 0 point is
// in the box wins. Δθ_S alone (s = 0 for every level) if none is.
inline Saturation lowest_level_first(const Matrix& jacobian, const Vector& task_vector, const Vector& lower,
                                     const Vector& upper, const Inverse& inverse, const Mask& free,
                                     const Vector& held, int fallback_critical) {
  const Eigen::Index nv = jacobian.cols();
  std::vector<Eigen::Index> starts{0};
  for (Eigen::Index size : inverse.level_sizes) starts.push_back(starts.back() + size);
  const Matrix free_columns = columns_of(jacobian, free);
  const Vector rest = -(jacobian * held);
  for (int p = static_cast<int>(inverse.level_sizes.size()) - 1; p >= 0; --p) {
    Vector kept = task_vector, level = Vector::Zero(task_vector.size());
    kept.tail(task_vector.size() - starts[p]).setZero();
    level.segment(starts[p], starts[p + 1] - starts[p]) = task_vector.segment(starts[p], starts[p + 1] - starts[p]);
    Vector base = held, a = Vector::Zero(nv);
    if (free.any()) {
      add_on(base, free, inverse.apply(free_columns, Vector(kept + rest)));
      add_on(a, free, inverse.apply(free_columns, level));
    }
    if (outside_box(base, lower, upper).any()) continue;  // the levels above p alone leave the box
    const auto [scale, critical] = task_scale(a, base, lower, upper, free);
    return Saturation{clip(Vector(base + scale * a), lower, upper), !free, scale, critical, p};
  }
  return Saturation{clip(held, lower, upper), !free, 0.0, fallback_critical};
}

// A velocity Δθ in [lower, upper] that follows J·Δθ = s·t with the largest s it can
// (reference.sns.saturate; Flacco et al. 2015, Algorithm 1): Δθ = Δθ_S + J_F#(s·t − J·Δθ_S), with
// Δθ_S the velocities of the joints held at a bound and J_F the columns of the free ones.
// `velocity` is the unconstrained Δθ (J#·t plus any null-space objective); J_F# is the
// primary inverse (Inverse::apply). Throws SingularJacobian if J_F# with all joints free does not exist.
inline Saturation saturate(const Matrix& jacobian, const Vector& task_vector, const Vector& lower,
                           const Vector& upper, const Inverse& inverse, Vector velocity) {
  const Eigen::Index rows = jacobian.rows(), nv = jacobian.cols();
  Mask free = Mask::Constant(nv, true);
  Vector held = Vector::Zero(nv);
  double best_scale = 0.0;
  Mask best_free = free;
  Vector best_held = held;
  int best_critical = -1;
  Vector a = Vector::Zero(nv);  // J_F#·t: the part of Δθ proportional to the task
  bool a_ready = false;         // computed with the last pass's velocity, for the same J_F
  while (true) {  // each pass holds one more joint, so at most nv passes
    const Mask outside = outside_box(velocity, lower, upper);
    if (!(outside && free).any()) return Saturation{clip(velocity, lower, upper), !free, 1.0, -1};
    if (!a_ready) {
      a.setZero();
      add_on(a, free, inverse.apply(columns_of(jacobian, free), task_vector));
    }
    a_ready = false;
    auto [scale, critical] = task_scale(a, velocity - a, lower, upper, free);
    if (scale > best_scale || best_critical < 0) {
      best_scale = scale;
      best_free = free;
      best_held = held;
      best_critical = critical;
    }
    if (critical < 0 || !free[critical] || !outside[critical]) {  // hold the joint furthest outside
      double largest = -2.0;
      for (Eigen::Index i = 0; i < nv; ++i) {
        if (!free[i]) continue;
        const double excess =
            outside[i] ? std::max(std::max(lower[i] - velocity[i], velocity[i] - upper[i]), 0.0) : -1.0;
        if (excess > largest) {
          largest = excess;
          critical = static_cast<int>(i);
        }
      }
    }
    free[critical] = false;
    held[critical] = velocity[critical] > upper[critical] ? upper[critical] : lower[critical];
    if (free.count() < rows) break;
    try {
      const Vector rest = task_vector - jacobian * held;
      velocity = held;
      const auto [moved, proportional] = inverse.apply_pair(columns_of(jacobian, free), rest, task_vector);
      add_on(velocity, free, moved);
      a.setZero();
      add_on(a, free, proportional);
      a_ready = true;
    } catch (const SingularJacobian&) {
      break;
    }
  }
  // no joint set follows the whole task: the best scaled one (s = 0, Δθ = 0 if none); with a
  // stack's priorities, its lowest level scaled first
  if (inverse.prioritized())
    return lowest_level_first(jacobian, task_vector, lower, upper, inverse, best_free, best_held, best_critical);
  velocity = best_held;
  if (best_scale > 0.0 && best_free.any()) {
    const Vector rest = best_scale * task_vector - jacobian * best_held;
    add_on(velocity, best_free, inverse.apply(columns_of(jacobian, best_free), rest));
  }
  return Saturation{clip(velocity, lower, upper), !best_free, best_scale, best_critical};
}

}  // namespace clik
