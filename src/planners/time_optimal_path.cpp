#include "kiwi_controller/planners/time_optimal_path.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace kiwi_controller {
namespace planners {

namespace {

double wrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

std::string at(const char* what, double s_m) {
  std::ostringstream out;
  out << what << " at s = " << s_m << " m";
  return out.str();
}

/// The raw polyline in (x, y, r·θ) over a monotone parameter t.
struct Polyline {
  std::vector<Eigen::Vector3d> point;
  std::vector<double> t;

  Eigen::Vector3d at(double tq) const {
    if (tq <= t.front()) return point.front();
    if (tq >= t.back()) return point.back();
    const std::size_t j = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), tq) - t.begin());
    const double span = t[j] - t[j - 1];
    const double w = span > 0.0 ? (tq - t[j - 1]) / span : 0.0;
    return (1.0 - w) * point[j - 1] + w * point[j];
  }
};

struct Fit {
  Eigen::Vector3d value = Eigen::Vector3d::Zero();
  Eigen::Vector3d d1 = Eigen::Vector3d::Zero();
  Eigen::Vector3d d2 = Eigen::Vector3d::Zero();
};

/// Local cubic regression (Gaussian weights of width σ, window ±3σ, at least four samples)
/// of values on a uniform grid t_k = t0 + k·h: value and first two derivatives. Cubic, not
/// quadratic: in a quadratic fit the cubic term biases the first derivative by f‴σ²/2
/// (0.3 % of the heading rate on a 0.6 m circle at σ = 5 cm).
class LocalCubic {
 public:
  LocalCubic(double t0, double h, std::vector<Eigen::Vector3d> values, double sigma)
      : t0_(t0), h_(h), values_(std::move(values)), sigma_(sigma) {}

  /// On the uniform grid t ∈ [t0, t0 + (n − 1) h] of `line`.
  static LocalCubic ofPolyline(const Polyline& line, double ta, double tb, double max_step, double sigma) {
    const int m = std::max(4, static_cast<int>(std::ceil((tb - ta) / max_step)) + 1);
    const double step = (tb - ta) / (m - 1);
    std::vector<Eigen::Vector3d> values(m);
    for (int k = 0; k < m; ++k) values[k] = line.at(ta + k * step);
    return LocalCubic(ta, step, std::move(values), sigma);
  }

  int size() const { return static_cast<int>(values_.size()); }
  double t(int k) const { return t0_ + k * h_; }

  Fit at(double t) const {
    const int n = size();
    int lo = static_cast<int>(std::ceil((t - 3.0 * sigma_ - t0_) / h_ - 1e-9));
    int hi = static_cast<int>(std::floor((t + 3.0 * sigma_ - t0_) / h_ + 1e-9));
    lo = std::max(lo, 0);
    hi = std::min(hi, n - 1);
    const int need = std::min(4, n) - 1;
    while (hi - lo < need) {
      if (lo > 0) --lo;
      if (hi - lo < need && hi < n - 1) ++hi;
    }
    const int terms = std::min(4, hi - lo + 1);
    // Basis (τ/ρ)^j / j!, ρ the window's half-width, for conditioning.
    const double rho = std::max({std::abs(t0_ + lo * h_ - t), std::abs(t0_ + hi * h_ - t), 1e-12});
    Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
    Eigen::Matrix<double, 4, 3> rhs = Eigen::Matrix<double, 4, 3>::Zero();
    const double inv2s2 = 0.5 / (sigma_ * sigma_);
    for (int k = lo; k <= hi; ++k) {
      const double tau = t0_ + k * h_ - t;
      const double w = std::exp(-tau * tau * inv2s2);
      const double z = tau / rho;
      const Eigen::Vector4d phi(1.0, z, 0.5 * z * z, z * z * z / 6.0);
      normal.noalias() += w * phi * phi.transpose();
      rhs.noalias() += w * phi * values_[k].transpose();
    }
    Eigen::Matrix<double, 4, 3> coef = Eigen::Matrix<double, 4, 3>::Zero();
    coef.topRows(terms) = normal.topLeftCorner(terms, terms).ldlt().solve(rhs.topRows(terms));
    Fit f;
    f.value = coef.row(0).transpose();
    f.d1 = coef.row(1).transpose() / rho;
    f.d2 = coef.row(2).transpose() / (rho * rho);
    return f;
  }

 private:
  double t0_, h_;
  std::vector<Eigen::Vector3d> values_;
  double sigma_;
};

/// One grid point of a piece: geometry only.
struct GridPoint {
  double s = 0.0;  // from the piece's start
  Pose2 pose = Pose2::Zero();
  Twist tangent = Twist::Zero();
  Twist tangent_rate = Twist::Zero();
};

/// The arc-length grid of the piece [ta, tb] of the polyline, fitted on its own so that a
/// cusp at either end is not rounded off. Steps are ds, shorter where the tangent turns
/// quickly (|J'| Δs ≤ max_turn |J|, down to ds / 64): the recursion holds J' ṡ² over a step.
std::vector<GridPoint> pieceGrid(const Polyline& line, double ta, double tb, double fine_step, double sigma,
                                 double ds, double max_turn, double r) {
  const LocalCubic fit = LocalCubic::ofPolyline(line, ta, tb, fine_step, sigma);
  const int m = fit.size();
  std::vector<double> s_table(m, 0.0);
  Eigen::Vector3d previous = fit.at(fit.t(0)).value;
  for (int k = 1; k < m; ++k) {
    const Eigen::Vector3d v = fit.at(fit.t(k)).value;
    s_table[k] = s_table[k - 1] + (v - previous).norm();
    previous = v;
  }
  const double length = s_table.back();
  std::vector<GridPoint> grid;
  if (!(length > 0.0)) return grid;

  auto point = [&](double target) {
    const int k = std::clamp(
        static_cast<int>(std::upper_bound(s_table.begin(), s_table.end(), target) - s_table.begin()) - 1, 0, m - 2);
    const double span = s_table[k + 1] - s_table[k];
    const double w = span > 0.0 ? std::clamp((target - s_table[k]) / span, 0.0, 1.0) : 0.0;
    const Fit f = fit.at(fit.t(k) + w * (fit.t(k + 1) - fit.t(k)));
    // s-derivatives by the chain rule: c' = ċ/|ċ|, c'' = (c̈ − (c'·c̈) c')/|ċ|².
    const double speed = std::max(f.d1.norm(), 1e-12);
    const Eigen::Vector3d c1 = f.d1 / speed;
    const Eigen::Vector3d c2 = (f.d2 - c1.dot(f.d2) * c1) / (speed * speed);
    GridPoint g;
    g.s = target;
    g.pose = Pose2(f.value.x(), f.value.y(), f.value.z() / r);
    const Eigen::Vector3d dpose(c1.x(), c1.y(), c1.z() / r);
    const Eigen::Vector3d d2pose(c2.x(), c2.y(), c2.z() / r);
    g.tangent = bodyTangent(g.pose, dpose);
    g.tangent_rate = bodyTangentRate(g.pose, dpose, d2pose);
    return g;
  };
  const double min_step = ds / 64.0;
  auto allowed = [&](const GridPoint& g) {
    const double turn = g.tangent_rate.norm() / std::max(g.tangent.norm(), 1e-12);
    return turn > 0.0 ? std::clamp(max_turn / turn, min_step, ds) : ds;
  };
  grid.push_back(point(0.0));
  while (grid.back().s < length) {
    const double s0 = grid.back().s;
    double h = allowed(grid.back());
    // Look ahead once, so that a step does not run into a sharp turn.
    if (s0 + h < length) h = std::min(h, allowed(point(s0 + h)));
    double next = s0 + h;
    if (next > length - 0.25 * h) next = length;
    grid.push_back(point(next));
  }
  // At least two steps: from rest to rest takes one step up and one down.
  if (grid.size() == 2) grid.insert(grid.begin() + 1, point(0.5 * length));
  return grid;
}

/// Largest x in [lo, hi] with pred(x), given pred(lo) and not pred(hi).
template <typename Pred>
double bisect(double lo, double hi, int steps, const Pred& pred) {
  for (int k = 0; k < steps; ++k) {
    const double mid = 0.5 * (lo + hi);
    if (pred(mid)) lo = mid;
    else hi = mid;
  }
  return lo;
}

/// TOPP-RA on one piece, from x = ṡ² = x_start (lowered to the controllable set if need be;
/// `start_lowered` then) to any x ≤ x_end. Appends its points (times from `t_start`, s from
/// `s_start`); returns the reason when infeasible, else "".
std::string solvePiece(const std::vector<GridPoint>& grid, const LimitsProvider& limits,
                       const HalfSpaceSet& velocity, int steps, double s_start, double t_start, double x_start,
                       double x_end, std::vector<TimeOptimalPoint>& out, double& piece_time, bool& start_lowered) {
  const int n = static_cast<int>(grid.size()) - 1;
  PlannerLimits scratch;
  double u_lo = 0.0, u_hi = 0.0;

  // 1. Maximum velocity curve.
  std::vector<double> x_max(n + 1);
  for (int i = 0; i <= n; ++i) {
    const GridPoint& g = grid[i];
    double x_vel = kUnbounded;
    for (int row = 0; row < velocity.size; ++row) {
      const double a = velocity.normal[row].dot(g.tangent);
      if (velocity.offset[row] < 0.0) return at("the velocity space excludes rest", s_start + g.s);
      if (a > 1e-12 * velocity.normal[row].norm()) {
        const double bound = velocity.offset[row] / a;
        x_vel = std::min(x_vel, bound * bound);
      }
    }
    if (!std::isfinite(x_vel)) return at("the velocity space does not bound the path's direction", s_start + g.s);
    if (!admissibleSddot(limits, g.tangent, g.tangent_rate, 0.0, scratch, u_lo, u_hi))
      return at("the acceleration space at rest admits no rate along the path", s_start + g.s);
    auto nonempty = [&](double x) {
      return admissibleSddot(limits, g.tangent, g.tangent_rate, x, scratch, u_lo, u_hi);
    };
    x_max[i] = nonempty(x_vel) ? x_vel : bisect(0.0, x_vel, steps, nonempty);
  }

  // 2. Controllable sets K_i = [0, k_i], backward from K_n = [0, x_end].
  std::vector<double> k_max(n + 1);
  k_max[n] = std::min(x_end, x_max[n]);
  for (int i = n - 1; i >= 0; --i) {
    const GridPoint& g = grid[i];
    const double h = grid[i + 1].s - g.s;
    const double next = k_max[i + 1];
    auto controllable = [&](double x) {
      if (!admissibleSddot(limits, g.tangent, g.tangent_rate, x, scratch, u_lo, u_hi)) return false;
      // Some admissible u lands in [0, k_{i+1}]. No tolerance on the upper end: the forward
      // pass rides k_i, and a slack here would accumulate over a braking run.
      return u_lo <= (next - x) / (2.0 * h) && u_hi >= -x / (2.0 * h) - 1e-12;
    };
    if (controllable(x_max[i])) k_max[i] = x_max[i];
    else if (!controllable(0.0)) return at("no speed from which the rest of the path can be followed", s_start + g.s);
    else k_max[i] = bisect(0.0, x_max[i], steps, controllable);
  }

  // 3. Forward: the largest admissible u that stays controllable.
  std::vector<double> x(n + 1, 0.0), u(n + 1, 0.0);
  x[0] = std::min(x_start, k_max[0]);
  start_lowered = x_start > k_max[0] * (1.0 + 1e-9) + 1e-12;
  for (int i = 0; i < n; ++i) {
    const GridPoint& g = grid[i];
    const double h = grid[i + 1].s - g.s;
    if (!admissibleSddot(limits, g.tangent, g.tangent_rate, x[i], scratch, u_lo, u_hi))
      return at("the forward pass left the admissible set", s_start + g.s);
    double ui = std::min(u_hi, (k_max[i + 1] - x[i]) / (2.0 * h));
    if (ui < u_lo - 1e-9 * (1.0 + std::abs(u_lo))) return at("the forward pass left the controllable set", s_start + g.s);
    ui = std::max(ui, u_lo);
    double xn = x[i] + 2.0 * ui * h;
    if (xn < 0.0) {
      if (xn < -1e-9 * (1.0 + x[i])) return at("the forward pass stalls", s_start + g.s);
      xn = 0.0;
    }
    u[i] = ui;
    x[i + 1] = xn;
  }

  // 4. Time, exact for constant s̈ on each step.
  double t = 0.0;
  for (int i = 0; i <= n; ++i) {
    if (i > 0) {
      const double denominator = std::sqrt(x[i - 1]) + std::sqrt(x[i]);
      if (!(denominator > 0.0)) return at("the schedule comes to rest inside the path", s_start + grid[i].s);
      t += 2.0 * (grid[i].s - grid[i - 1].s) / denominator;
    }
    TimeOptimalPoint p;
    p.s_m = s_start + grid[i].s;
    p.pose = grid[i].pose;
    p.tangent = grid[i].tangent;
    p.tangent_rate = grid[i].tangent_rate;
    p.sdot = std::sqrt(x[i]);
    p.sdot_max = std::sqrt(x_max[i]);
    p.sddot = u[i];
    p.time_s = t_start + t;
    p.piece_start = i == 0;
    out.push_back(p);
  }
  piece_time = t;
  return "";
}

TimeOptimalResult failed(TimeOptimalResult result, const std::string& reason) {
  result.feasible = false;
  result.reason = reason;
  return result;
}

TimeOptimalResult stillResult(TimeOptimalResult result, const Pose2& pose) {
  TimeOptimalPoint p;
  p.pose = pose;
  p.piece_start = true;
  result.points.assign(1, p);
  result.feasible = true;
  return result;
}

struct NoiseEstimate {
  double noise_m = 0.0;    ///< per-coordinate standard deviation
  double spacing_m = 0.0;  ///< median distance between consecutive samples
};

/// Sample noise from the residual of each sample against the 7-point cubic Savitzky–Golay
/// fit of its neighbours (by index: the poses come at a steady rate). A smooth path leaves
/// residuals of order δ⁴ f⁗, i.i.d. noise of std σ_n leaves √(2/3) σ_n; the median over
/// samples and coordinates ignores the few kinks.
NoiseEstimate estimateNoise(const std::vector<Eigen::Vector3d>& c) {
  NoiseEstimate e;
  std::vector<double> values;
  for (std::size_t j = 1; j < c.size(); ++j) values.push_back((c[j] - c[j - 1]).norm());
  if (values.empty()) return e;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2), values.end());
  e.spacing_m = values[values.size() / 2];
  if (c.size() < 7) return e;
  static constexpr double kWeights[7] = {-2.0, 3.0, 6.0, 7.0, 6.0, 3.0, -2.0};
  values.clear();
  for (std::size_t j = 3; j + 3 < c.size(); ++j) {
    Eigen::Vector3d fit = Eigen::Vector3d::Zero();
    for (std::size_t m = 0; m < 7; ++m) fit += kWeights[m] / 21.0 * c[j - 3 + m];
    const Eigen::Vector3d residual = c[j] - fit;
    for (int axis = 0; axis < 3; ++axis) values.push_back(std::abs(residual(axis)));
  }
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2), values.end());
  e.noise_m = values[values.size() / 2] / (0.6745 * std::sqrt(2.0 / 3.0));
  return e;
}

/// The automatic smoothing width: the curvature noise of a local fit of width σ to samples δ
/// apart with noise σ_n goes as σ_n / (σ² √(σ/δ)), so σ = 2.5 (σ_n² δ)^(1/5) keeps it about
/// constant (calibrated: 1 cm of noise on 1 cm steps → σ ≈ 0.17 m, within ~1 % of the clean
/// time on a line; 3 mm → 0.09 m). At least 2 cm (on a smooth path 1 cm changes the time by
/// 0.3 %; a path with true kinks has no limit, it would have to stop at each) and 0.6 sample
/// spacings (a polyline of sparse samples has chord corners).
double smoothingWidth(const NoiseEstimate& e) {
  const double from_noise = 2.5 * std::pow(e.noise_m * e.noise_m * e.spacing_m, 0.2);
  return std::clamp(std::max({0.02, 0.6 * e.spacing_m, from_noise}), 0.02, 0.5);
}

/// Sets line.t to the chord length of a first fit (the raw chord length runs ahead of the
/// distance driven when noise zigzags the polyline: ~1.5× for 1 cm of noise on 1 cm steps,
/// and a width σ in it would be a narrower width in metres).
void reparameterise(Polyline& line, double fine, double sigma) {
  line.t.assign(line.point.size(), 0.0);
  for (std::size_t j = 1; j < line.point.size(); ++j)
    line.t[j] = line.t[j - 1] + (line.point[j] - line.point[j - 1]).norm();
  if (!(line.t.back() > 0.0)) return;
  const LocalCubic first = LocalCubic::ofPolyline(line, 0.0, line.t.back(), fine, sigma);
  std::vector<double> t2(line.t.size(), 0.0);
  Eigen::Vector3d previous = first.at(0.0).value;
  for (std::size_t j = 1; j < line.t.size(); ++j) {
    const Eigen::Vector3d v = first.at(line.t[j]).value;
    t2[j] = t2[j - 1] + (v - previous).norm();
    previous = v;
  }
  line.t = std::move(t2);
}

/// ṡ² of a twist: its squared norm in the metric (x, y, r·θ), where |J| = 1.
double metricDot(const Twist& a, const Twist& b, double r) { return a.x() * b.x() + a.y() * b.y() + r * r * a.z() * b.z(); }

/// TOPP-RA on each piece in turn (they meet at rest): the first from x_start, the last to at
/// most x_end.
TimeOptimalResult solvePieces(TimeOptimalResult result, const std::vector<std::vector<GridPoint>>& pieces,
                              const LimitsProvider& limits, int steps, double x_start, double x_end,
                              const Pose2& still_pose) {
  HalfSpaceSet velocity;
  {
    PlannerLimits at_rest;
    limits.update(Twist::Zero(), at_rest);
    velocity = at_rest.velocity_space;
  }
  std::size_t last = pieces.size();
  for (std::size_t p = 0; p < pieces.size(); ++p)
    if (!pieces[p].empty()) last = p;
  double s_start = 0.0, t_start = 0.0;
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    const std::vector<GridPoint>& grid = pieces[p];
    if (grid.empty()) continue;
    const bool first = result.pieces == 0;
    double piece_time = 0.0;
    bool lowered = false;
    const std::string reason = solvePiece(grid, limits, velocity, steps, s_start, t_start, first ? x_start : 0.0,
                                          p == last ? x_end : 0.0, result.points, piece_time, lowered);
    if (!reason.empty()) return failed(result, reason);
    if (first) result.start_lowered = lowered;
    s_start += grid.back().s;
    t_start += piece_time;
    ++result.pieces;
  }
  if (result.points.empty()) return stillResult(result, still_pose);
  result.length_m = s_start;
  result.time_s = t_start;
  result.feasible = true;
  return result;
}

/// A ramp's geometry at time t into it: q = from + t q̇, ṡ = |q|, J = q/ṡ and
/// J' = (q̇ − J s̈)/ṡ² with s̈ = ⟨q, q̇⟩/ṡ (so that J s̈ + J' ṡ² = q̇). At ṡ = 0 (a stop) J is
/// the direction of q̇ on the side given by `after`, J' = 0 (q runs straight through 0).
struct RampState {
  Twist q = Twist::Zero();
  double sdot = 0.0;
  Twist tangent = Twist::Zero();
  Twist tangent_rate = Twist::Zero();
};

constexpr double kStopSpeed = 1e-6;  // [m/s] ṡ below this is a stop (a cusp: pieces meet at rest)

RampState rampState(const TwistRamp& ramp, double t, double r, bool after) {
  RampState g;
  const Twist rate = ramp.duration_s > 0.0 ? Twist((ramp.to - ramp.from) / ramp.duration_s) : Twist::Zero();
  g.q = ramp.from + t * rate;
  g.sdot = std::sqrt(metricDot(g.q, g.q, r));
  if (g.sdot > kStopSpeed) {
    g.tangent = g.q / g.sdot;
    const double sddot = metricDot(g.q, rate, r) / g.sdot;
    g.tangent_rate = (rate - g.tangent * sddot) / (g.sdot * g.sdot);
  } else {
    const double norm = std::sqrt(metricDot(rate, rate, r));
    if (norm > 0.0) g.tangent = (after ? 1.0 : -1.0) * rate / norm;
  }
  return g;
}

/// Arc length over [t0, t1] of a ramp (Simpson: |q| is the root of a quadratic in t).
double rampLength(const TwistRamp& ramp, double t0, double t1, double r) {
  auto speed = [&](double t) { return rampState(ramp, t, r, true).sdot; };
  return (t1 - t0) / 6.0 * (speed(t0) + 4.0 * speed(0.5 * (t0 + t1)) + speed(t1));
}

/// The grid of a schedule of twist ramps, cut into pieces at its stops: steps of at most ds
/// in s (and half a moving stretch of a ramp), shorter where the tangent turns quickly
/// (|J'| Δs ≤ max_turn |J|, down to ds / 64), a point at each ramp's ends (J' jumps there).
std::vector<std::vector<GridPoint>> rampGrid(const std::vector<TwistRamp>& ramps, double r, double ds,
                                             double max_turn) {
  std::vector<std::vector<GridPoint>> pieces(1);
  const double min_step = ds / 64.0;
  double s = 0.0;
  auto add = [&](const RampState& g, const Pose2& pose) {
    GridPoint p;
    p.s = s;
    p.pose = pose;
    p.tangent = g.tangent;
    p.tangent_rate = g.tangent_rate;
    pieces.back().push_back(p);
  };
  auto endPiece = [&]() {
    if (pieces.back().size() < 2 || !(pieces.back().back().s > 1e-9)) pieces.back().clear();
    if (!pieces.back().empty()) pieces.emplace_back();
    s = 0.0;
  };
  auto allowed = [&](const RampState& g) {
    const double turn = g.tangent_rate.norm() / std::max(g.tangent.norm(), 1e-12);
    return turn > 0.0 ? std::clamp(max_turn / turn, min_step, ds) : ds;
  };
  // Pose after t on a ramp (substeps at their middle twists; for the output only).
  auto advance = [&](const TwistRamp& ramp, Pose2 pose, double t0, double t1, int substeps) {
    const double h = (t1 - t0) / substeps;
    for (int j = 0; j < substeps; ++j) pose = integrateTwist(pose, rampState(ramp, t0 + (j + 0.5) * h, r, true).q, h);
    return pose;
  };
  for (const TwistRamp& ramp : ramps) {
    if (!(ramp.duration_s > 0.0)) continue;
    const double T = ramp.duration_s;
    // Where |q| is smallest (|q|² is a convex quadratic in t): a stop if it reaches 0.
    const Twist d = ramp.to - ramp.from;
    const double dd = metricDot(d, d, r);
    const double t_min = dd > 0.0 ? std::clamp(-metricDot(ramp.from, d, r) / dd * T, 0.0, T) : 0.0;
    const bool stops = rampState(ramp, t_min, r, true).sdot <= kStopSpeed;
    std::vector<std::pair<double, double>> runs;  // moving stretches of t
    if (!stops) runs.emplace_back(0.0, T);
    else if (dd > 0.0) {
      if (t_min > 0.0) runs.emplace_back(0.0, t_min);
      if (t_min < T) runs.emplace_back(t_min, T);
    }
    for (const auto& run : runs) {
      const double a = run.first, b = run.second;
      if (a > 0.0 || (stops && t_min <= 0.0)) endPiece();  // this run starts at a stop
      const double run_length = rampLength(ramp, a, b, r);
      Pose2 pose = a > 0.0 ? advance(ramp, ramp.start, 0.0, a, 16) : ramp.start;
      double t = a;
      RampState g = rampState(ramp, t, r, true);
      if (pieces.back().empty()) add(g, pose);
      else {
        // The previous ramp's last point is this one's first: J' of the step that follows.
        pieces.back().back().tangent_rate = g.tangent_rate;
        pieces.back().back().pose = pose;
      }
      while (t < b) {
        const double h = std::min(allowed(g), 0.5 * run_length);
        // The time for that arc length (ṡ at both ends of a first guess), then a look ahead.
        double dt = g.sdot > 0.0 ? std::min(b - t, h / g.sdot) : b - t;
        const double sdot_guess = rampState(ramp, t + dt, r, true).sdot;
        if (g.sdot + sdot_guess > 0.0) dt = std::min(b - t, 2.0 * h / (g.sdot + sdot_guess));
        const RampState ahead = rampState(ramp, t + dt, r, true);
        const double h_ahead = std::min(allowed(ahead), 0.5 * run_length);
        if (h_ahead < h && g.sdot + ahead.sdot > 0.0) dt = std::min(dt, 2.0 * h_ahead / (g.sdot + ahead.sdot));
        dt = std::max(dt, (b - a) / 1024.0);  // a bound on the steps (J' is small where ṡ is)
        const double next = b - (t + dt) < 0.25 * dt ? b : t + dt;
        pose = advance(ramp, pose, t, next, 4);
        s += rampLength(ramp, t, next, r);
        t = next;
        // At a stop that ends the run, J is the direction q came from.
        g = rampState(ramp, t, r, t < b);
        add(g, pose);
      }
    }
    if (stops && t_min >= T) endPiece();
  }
  endPiece();
  return pieces;
}

}  // namespace

Twist periodTwist(const Pose2& from, const Pose2& to, double dt_s) {
  const double c = std::cos(from.z()), s = std::sin(from.z());
  const double dx = to.x() - from.x(), dy = to.y() - from.y();
  const double bx = c * dx + s * dy, by = -s * dx + c * dy;  // displacement in the start frame
  const double turn = wrapAngle(to.z() - from.z());
  const double w = turn / dt_s;
  if (std::abs(turn) < 1e-9) return Twist(bx / dt_s, by / dt_s, w);
  // integrateTwist: (bx, by) = [[a, −b], [b, a]] (v_x, v_y), a = sin Δθ / ω, b = (1 − cos Δθ) / ω.
  const double a = std::sin(turn) / w, b = (1.0 - std::cos(turn)) / w;
  const double det = a * a + b * b;
  return Twist((a * bx + b * by) / det, (-b * bx + a * by) / det, w);
}

std::vector<TwistRamp> continuousScheduleOfPeriods(const std::vector<Pose2>& poses, const Twist& twist_before,
                                                   double period_s) {
  std::vector<TwistRamp> ramps;
  if (!(period_s > 0.0) || poses.size() < 2) return ramps;
  const std::size_t n = poses.size() - 1;
  std::vector<Twist> c(n + 1);
  c[0] = twist_before;
  for (std::size_t k = 1; k <= n; ++k) c[k] = periodTwist(poses[k - 1], poses[k], period_s);
  // The staircase's pose in the middle of period k.
  auto middle = [&](std::size_t k) { return integrateTwist(poses[k - 1], c[k], 0.5 * period_s); };
  ramps.push_back(TwistRamp{poses.front(), 0.5 * (c[0] + c[1]), c[1], 0.5 * period_s});
  for (std::size_t k = 1; k < n; ++k) ramps.push_back(TwistRamp{middle(k), c[k], c[k + 1], period_s});
  ramps.push_back(TwistRamp{middle(n), c[n], c[n], 0.5 * period_s});
  return ramps;
}

Pose2 rampPose(const TwistRamp& ramp, double t_s, int substeps) {
  Pose2 pose = ramp.start;
  const int m = std::max(1, substeps);
  const double h = t_s / m;
  const Twist rate = ramp.duration_s > 0.0 ? Twist((ramp.to - ramp.from) / ramp.duration_s) : Twist::Zero();
  for (int j = 0; j < m; ++j) pose = integrateTwist(pose, ramp.from + ((j + 0.5) * h) * rate, h);
  return pose;
}

TimeOptimalResult timeOptimalTraversalOfRamps(const std::vector<TwistRamp>& ramps, const LimitsProvider& limits,
                                              const TimeOptimalParams& params) {
  TimeOptimalResult result;
  if (!(params.ds_m > 0.0)) return failed(result, "ds_m: must be > 0");
  if (!(params.max_tangent_turn > 0.0)) return failed(result, "max_tangent_turn: must be > 0");
  if (params.bisection_steps < 1) return failed(result, "bisection_steps: must be >= 1");
  if (ramps.empty()) return failed(result, "ramps: empty");
  for (std::size_t j = 0; j < ramps.size(); ++j) {
    const TwistRamp& ramp = ramps[j];
    if (!ramp.start.allFinite() || !ramp.from.allFinite() || !ramp.to.allFinite() || !std::isfinite(ramp.duration_s))
      return failed(result, "ramps[" + std::to_string(j) + "]: not finite");
    if (ramp.duration_s < 0.0) return failed(result, "ramps[" + std::to_string(j) + "].duration_s: must be >= 0");
  }
  const double r = params.rotation_radius_m > 0.0 ? params.rotation_radius_m : limits.model().base_radius_m;
  if (!(r > 0.0)) return failed(result, "rotation_radius_m: must be > 0 (the model has no base radius)");
  result.rotation_radius_m = r;
  const std::vector<std::vector<GridPoint>> pieces = rampGrid(ramps, r, params.ds_m, params.max_tangent_turn);
  return solvePieces(result, pieces, limits, params.bisection_steps, metricDot(ramps.front().from, ramps.front().from, r),
                     metricDot(ramps.back().to, ramps.back().to, r), ramps.front().start);
}

TimeOptimalResult timeOptimalTraversalOfPeriods(const std::vector<Pose2>& poses, const Twist& twist_before,
                                                double period_s, const LimitsProvider& limits,
                                                const TimeOptimalParams& params) {
  TimeOptimalResult result;
  if (!(period_s > 0.0)) return failed(result, "period_s: must be > 0");
  if (poses.size() < 2) return failed(result, "poses: fewer than 2");
  for (std::size_t j = 0; j < poses.size(); ++j)
    if (!poses[j].allFinite()) return failed(result, "poses[" + std::to_string(j) + "]: not finite");
  if (!twist_before.allFinite()) return failed(result, "twist_before: not finite");
  return timeOptimalTraversalOfRamps(continuousScheduleOfPeriods(poses, twist_before, period_s), limits, params);
}

Twist bodyTangent(const Pose2& pose, const Eigen::Vector3d& dpose) {
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  return Twist(c * dpose.x() + s * dpose.y(), -s * dpose.x() + c * dpose.y(), dpose.z());
}

Twist bodyTangentRate(const Pose2& pose, const Eigen::Vector3d& dpose, const Eigen::Vector3d& d2pose) {
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  // d/ds (R(θ)ᵀ p') = R(θ)ᵀ p'' − θ' S R(θ)ᵀ p', with −S w = (w_y, −w_x).
  const double wx = c * dpose.x() + s * dpose.y();
  const double wy = -s * dpose.x() + c * dpose.y();
  const double w = dpose.z();
  return Twist(c * d2pose.x() + s * d2pose.y() + w * wy, -s * d2pose.x() + c * d2pose.y() - w * wx,
               d2pose.z());
}

bool admissibleSddot(const LimitsProvider& limits, const Twist& tangent, const Twist& tangent_rate,
                     double x, PlannerLimits& scratch, double& u_min, double& u_max) {
  u_min = -kUnbounded;
  u_max = kUnbounded;
  if (!(x >= 0.0)) return false;
  const Twist q = tangent * std::sqrt(x);
  limits.update(q, scratch);
  const HalfSpaceSet& v = scratch.velocity_space;
  for (int row = 0; row < v.size; ++row)
    if (v.normal[row].dot(q) > v.offset[row] + 1e-9 * (1.0 + std::abs(v.offset[row]))) return false;
  const HalfSpaceSet& a = scratch.acceleration_space;
  const double tangent_norm = tangent.norm();
  for (int row = 0; row < a.size; ++row) {
    const Eigen::Vector3d& normal = a.normal[row];
    const double along = normal.dot(tangent);
    const double room = a.offset[row] - normal.dot(tangent_rate) * x;
    if (std::abs(along) <= 1e-12 * normal.norm() * tangent_norm) {
      // u cannot change this row: it holds or not.
      if (room < -1e-9 * (1.0 + std::abs(a.offset[row]))) return false;
      continue;
    }
    if (along > 0.0) u_max = std::min(u_max, room / along);
    else u_min = std::max(u_min, room / along);
  }
  return u_min <= u_max;
}

TimeOptimalResult timeOptimalTraversal(const std::vector<Pose2>& path_odom, const LimitsProvider& limits,
                                       const TimeOptimalParams& params) {
  TimeOptimalResult result;
  if (!(params.ds_m > 0.0)) return failed(result, "ds_m: must be > 0");
  if (!(params.max_tangent_turn > 0.0)) return failed(result, "max_tangent_turn: must be > 0");
  if (!(params.smoothing_m >= 0.0)) return failed(result, "smoothing_m: must be >= 0 (0: from the noise)");
  if (!(params.min_sample_spacing_m >= 0.0)) return failed(result, "min_sample_spacing_m: must be >= 0");
  if (params.bisection_steps < 1) return failed(result, "bisection_steps: must be >= 1");
  if (path_odom.size() < 2) return failed(result, "path_odom: fewer than 2 poses");
  for (std::size_t j = 0; j < path_odom.size(); ++j)
    if (!path_odom[j].allFinite()) return failed(result, "path_odom[" + std::to_string(j) + "]: not finite");
  if (!params.start_twist.allFinite()) return failed(result, "start_twist: not finite");
  if (!params.end_twist.allFinite()) return failed(result, "end_twist: not finite");
  const double r = params.rotation_radius_m > 0.0 ? params.rotation_radius_m : limits.model().base_radius_m;
  if (!(r > 0.0)) return failed(result, "rotation_radius_m: must be > 0 (the model has no base radius)");
  result.rotation_radius_m = r;

  // Metric coordinates (x, y, r·θ) with θ unwrapped; exact repeats (standing still) dropped.
  std::vector<Eigen::Vector3d> metric;
  metric.reserve(path_odom.size());
  double theta = path_odom.front().z();
  metric.emplace_back(path_odom.front().x(), path_odom.front().y(), r * theta);
  for (std::size_t j = 1; j < path_odom.size(); ++j) {
    theta += wrapAngle(path_odom[j].z() - path_odom[j - 1].z());
    const Eigen::Vector3d c(path_odom[j].x(), path_odom[j].y(), r * theta);
    if (c != metric.back()) metric.push_back(c);
  }
  if (metric.size() < 2) return stillResult(result, path_odom.front());

  const NoiseEstimate noise = estimateNoise(metric);
  result.noise_m = noise.noise_m;
  const double sigma = params.smoothing_m > 0.0 ? params.smoothing_m : smoothingWidth(noise);
  result.smoothing_m = sigma;
  // The fits' sample step: every raw sample used (noise averages out), 4–16 per width.
  const double fine = std::clamp(0.5 * noise.spacing_m, sigma / 16.0, sigma / 4.0);

  // Thinned: a robot standing still jitters in place.
  Polyline line;
  line.point.push_back(metric.front());
  for (std::size_t j = 1; j < metric.size(); ++j) {
    if ((metric[j] - line.point.back()).norm() >= params.min_sample_spacing_m) line.point.push_back(metric[j]);
    else if (j + 1 == metric.size() && line.point.size() > 1) line.point.back() = metric[j];  // keep the end
  }
  if (line.point.size() < 2) return stillResult(result, path_odom.front());
  reparameterise(line, fine, sigma);

  // Cusps: where the fitted tangent of the whole path reverses. The cut goes through the raw
  // sample farthest along the incoming direction, so that neither side keeps a hook.
  std::vector<std::size_t> cuts{0};
  {
    const LocalCubic whole = LocalCubic::ofPolyline(line, 0.0, line.t.back(), fine, sigma);
    Eigen::Vector3d previous = whole.at(0.0).d1;
    for (int k = 1; k < whole.size(); ++k) {
      const Eigen::Vector3d d = whole.at(whole.t(k)).d1;
      const double f0 = previous.dot(previous), f1 = previous.dot(d);
      if (f1 < 0.0) {
        const double t_cusp = whole.t(k - 1) + f0 / (f0 - f1) * (whole.t(k) - whole.t(k - 1));
        const Eigen::Vector3d incoming = previous;
        std::size_t best = cuts.back();
        double best_along = -kUnbounded;
        for (std::size_t j = cuts.back() + 1; j + 1 < line.point.size(); ++j) {
          if (line.t[j] < t_cusp - 3.0 * sigma) continue;
          if (line.t[j] > t_cusp + 3.0 * sigma) break;
          const double along = incoming.dot(line.point[j]);
          if (along > best_along) {
            best_along = along;
            best = j;
          }
        }
        if (best > cuts.back()) cuts.push_back(best);
      }
      previous = d;
    }
  }
  cuts.push_back(line.point.size() - 1);

  std::vector<std::vector<GridPoint>> pieces;
  for (std::size_t p = 0; p + 1 < cuts.size(); ++p) {
    if (cuts[p + 1] <= cuts[p]) continue;
    // Each piece parameterised and fitted on its own.
    Polyline piece;
    piece.point.assign(line.point.begin() + static_cast<std::ptrdiff_t>(cuts[p]),
                       line.point.begin() + static_cast<std::ptrdiff_t>(cuts[p + 1]) + 1);
    reparameterise(piece, fine, sigma);
    if (!(piece.t.back() > 0.0)) continue;
    pieces.push_back(pieceGrid(piece, 0.0, piece.t.back(), fine, sigma, params.ds_m, params.max_tangent_turn, r));
  }
  return solvePieces(result, pieces, limits, params.bisection_steps, metricDot(params.start_twist, params.start_twist, r),
                     metricDot(params.end_twist, params.end_twist, r), path_odom.front());
}

}  // namespace planners
}  // namespace kiwi_controller
