#include "telemand/rt/ft_calibration.hpp"

#include <urdf_model/model.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "model_urdf.hpp"

namespace telemand::rt {

namespace {

using Matrix10 = Eigen::Matrix<double, 10, 10>;
using Vector10 = Eigen::Matrix<double, 10, 1>;
using Design = Eigen::Matrix<double, 6, 10>;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) noexcept {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

// Rows of the design matrix for one pose: [f; t] = A x, x = [b_f, b_t, m, m c].
Design design_rows(const Eigen::Vector3d& g) noexcept {
  Design A = Design::Zero();
  A.block<3, 3>(0, 0).setIdentity();
  A.block<3, 1>(0, 6) = g;
  A.block<3, 3>(3, 3).setIdentity();
  A.block<3, 3>(3, 7) = -skew(g);  // c x (m g) = -(g x (m c))
  return A;
}

// Column equilibration D (unit-norm columns) and the eigen-decomposition of D M D.
struct Normal {
  Matrix10 M = Matrix10::Zero();
  Vector10 v = Vector10::Zero();
  Vector10 d = Vector10::Zero();
  Eigen::SelfAdjointEigenSolver<Matrix10> eig;
  double condition = std::numeric_limits<double>::infinity();
};

void equilibrate_and_decompose(Normal& n) noexcept {
  for (int j = 0; j < 10; ++j) n.d[j] = n.M(j, j) > 0.0 ? 1.0 / std::sqrt(n.M(j, j)) : 0.0;
  const Matrix10 Ms = n.d.asDiagonal() * n.M * n.d.asDiagonal();
  n.eig.compute(Ms);
  const double lmax = n.eig.eigenvalues().maxCoeff();
  const double lmin = n.eig.eigenvalues().minCoeff();
  // cond(A D) = sqrt(cond(D M D)), M = A^T A.
  n.condition = (lmin > lmax * 1e-30 && lmin > 0.0) ? std::sqrt(lmax / lmin) : std::numeric_limits<double>::infinity();
}

// Half-angle-like spread of unit directions: asin(sqrt(2 lambda_2)) of their centred scatter.
double direction_spread(std::span<const FtPoseMeasurement> poses) noexcept {
  const auto n = static_cast<double>(poses.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : poses) mean += p.g_sensor.normalized();
  mean /= n;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : poses) {
    const Eigen::Vector3d u = p.g_sensor.normalized() - mean;
    C += u * u.transpose();
  }
  C /= n;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C, Eigen::EigenvaluesOnly);
  const double l2 = std::max(0.0, eig.eigenvalues()[1]);  // ascending: [0] smallest, [1] middle
  return std::asin(std::min(1.0, std::sqrt(2.0 * l2)));
}

template <std::size_t N, typename... Args>
void say(std::array<char, N>& out, const char* fmt, Args... args) noexcept {
  std::snprintf(out.data(), out.size(), fmt, args...);
}

}  // namespace

const char* ft_solve_status_name(FtSolveStatus s) noexcept {
  switch (s) {
    case FtSolveStatus::kOk:
      return "ok";
    case FtSolveStatus::kTooFewPoses:
      return "too few poses";
    case FtSolveStatus::kNonFinite:
      return "non-finite input";
    case FtSolveStatus::kPoorSpread:
      return "poor orientation spread";
    case FtSolveStatus::kIllConditioned:
      return "ill-conditioned";
    case FtSolveStatus::kBadMass:
      return "implausible mass";
    case FtSolveStatus::kResidualTooLarge:
      return "residual too large";
  }
  return "unknown";
}

Vector6 ft_residual(const FtPoseMeasurement& pose, const FtCalibration& cal) noexcept {
  return correct_wrench(pose.F_sensor_mean, cal, pose.g_sensor, Eigen::Isometry3d::Identity());
}

FtSolveResult solve_ft_calibration(std::span<const FtPoseMeasurement> poses_in, const FtSolveLimits& limits) noexcept {
  FtSolveResult r;
  const std::span<const FtPoseMeasurement> poses = poses_in.first(std::min<std::size_t>(poses_in.size(), kFtMaxPoses));
  r.n_poses = static_cast<int>(poses.size());
  const int min_poses = std::max(limits.min_poses, 2);
  if (r.n_poses < min_poses) {
    r.status = FtSolveStatus::kTooFewPoses;
    say(r.reason, "%d poses, at least %d needed", r.n_poses, min_poses);
    return r;
  }
  for (int i = 0; i < r.n_poses; ++i) {
    const auto& p = poses[static_cast<std::size_t>(i)];
    if (!p.g_sensor.allFinite() || !p.F_sensor_mean.allFinite() || p.g_sensor.norm() < 1e-6) {
      r.status = FtSolveStatus::kNonFinite;
      say(r.reason, "pose %d: non-finite reading or zero gravity vector", i + 1);
      return r;
    }
  }

  r.direction_spread_rad = direction_spread(poses);
  Normal n;
  for (const auto& p : poses) {
    const Design A = design_rows(p.g_sensor);
    n.M.noalias() += A.transpose() * A;
    n.v.noalias() += A.transpose() * p.F_sensor_mean;
  }
  equilibrate_and_decompose(n);
  r.condition = n.condition;
  constexpr double kDeg = 180.0 / M_PI;
  if (r.direction_spread_rad < limits.min_direction_spread_rad) {
    r.status = FtSolveStatus::kPoorSpread;
    say(r.reason,
        "gravity directions in the sensor frame spread %.1f deg, at least %.1f deg needed (vary the orientation more)",
        r.direction_spread_rad * kDeg, limits.min_direction_spread_rad * kDeg);
    return r;
  }
  if (!(r.condition <= limits.max_condition)) {
    r.status = FtSolveStatus::kIllConditioned;
    say(r.reason, "condition number %.3g of the design matrix over the bound %.3g (poses too similar)", r.condition,
        limits.max_condition);
    return r;
  }

  // x = D (D M D)^-1 D v.
  const Vector10 rhs = n.eig.eigenvectors().transpose() * n.d.cwiseProduct(n.v);
  const Vector10 y = n.eig.eigenvectors() * rhs.cwiseQuotient(n.eig.eigenvalues());
  const Vector10 x = n.d.cwiseProduct(y);
  FtCalibration& cal = r.estimate;
  cal.bias_force_N = x.segment<3>(0);
  cal.bias_torque_Nm = x.segment<3>(3);
  cal.load_mass_kg = x[6];
  cal.load_com_sensor_m = std::abs(x[6]) > 1e-12 ? Eigen::Vector3d(x.segment<3>(7) / x[6]) : Eigen::Vector3d::Zero();

  double sum_f = 0.0, sum_t = 0.0;
  for (int i = 0; i < r.n_poses; ++i) {
    const Vector6 e = ft_residual(poses[static_cast<std::size_t>(i)], cal);
    const double ef = e.head<3>().norm(), et = e.tail<3>().norm();
    sum_f += ef * ef;
    sum_t += et * et;
    if (ef > r.max_force_residual_N) {
      r.max_force_residual_N = ef;
      r.worst_pose = i;
    }
    r.max_torque_residual_Nm = std::max(r.max_torque_residual_Nm, et);
  }
  r.rms_force_N = std::sqrt(sum_f / r.n_poses);
  r.rms_torque_Nm = std::sqrt(sum_t / r.n_poses);

  if (!(cal.load_mass_kg > 0.0 && cal.load_mass_kg <= limits.max_mass_kg)) {
    r.status = FtSolveStatus::kBadMass;
    say(r.reason, "estimated mass %.4g kg outside (0, %.3g] kg", cal.load_mass_kg, limits.max_mass_kg);
    return r;
  }
  if (!(r.rms_force_N <= limits.max_rms_force_N) || !(r.rms_torque_Nm <= limits.max_rms_torque_Nm)) {
    r.status = FtSolveStatus::kResidualTooLarge;
    say(r.reason,
        "residual RMS %.4g N / %.4g Nm over the bound %.3g N / %.3g Nm (worst pose %d: %.4g N); arm moving, in "
        "contact, or the load changed",
        r.rms_force_N, r.rms_torque_Nm, limits.max_rms_force_N, limits.max_rms_torque_Nm, r.worst_pose + 1,
        r.max_force_residual_N);
    return r;
  }
  r.status = FtSolveStatus::kOk;
  say(r.reason, "%d poses, spread %.1f deg, condition %.3g, residual RMS %.4g N / %.4g Nm", r.n_poses,
      r.direction_spread_rad * kDeg, r.condition, r.rms_force_N, r.rms_torque_Nm);
  return r;
}

// ------------------------------------------------------------------ accumulator ----

void FtSampleAccumulator::start(int n_samples, int n_joints) noexcept {
  target_ = std::max(1, n_samples);
  count_ = 0;
  n_joints_ = std::clamp(n_joints, 0, kMaxJoints);
  have_seq_ = false;
  sum_.setZero();
  sum_sq_.setZero();
  first_.setZero();
  q_sum_.setZero(n_joints_);
}

bool FtSampleAccumulator::add(std::uint64_t seq, const Vector6& F_sensor_raw, const JointVec& q_rad) noexcept {
  if (complete()) return true;
  if (have_seq_ && seq == last_seq_) return false;
  if (!F_sensor_raw.allFinite()) return false;
  have_seq_ = true;
  last_seq_ = seq;
  if (count_ == 0) first_ = F_sensor_raw;
  const Vector6 d = F_sensor_raw - first_;
  sum_ += d;
  sum_sq_ += d.cwiseProduct(d);
  for (int i = 0; i < n_joints_ && i < q_rad.size(); ++i) q_sum_[i] += q_rad[i];
  ++count_;
  return complete();
}

Vector6 FtSampleAccumulator::mean() const noexcept {
  if (count_ == 0) return Vector6::Zero();
  return first_ + sum_ / static_cast<double>(count_);
}

Vector6 FtSampleAccumulator::std_dev() const noexcept {
  if (count_ < 2) return Vector6::Zero();
  const double n = static_cast<double>(count_);
  const Vector6 var = (sum_sq_ - sum_.cwiseProduct(sum_) / n) / (n - 1.0);
  return var.cwiseMax(0.0).cwiseSqrt();
}

JointVec FtSampleAccumulator::q_mean() const noexcept {
  JointVec q = q_sum_;
  if (count_ > 0) q /= static_cast<double>(count_);
  return q;
}

// ------------------------------------------------------------------ pose set ----

Eigen::Vector3d gravity_in_sensor_at(const ArmModel& model, const JointVec& q) noexcept {
  Eigen::Isometry3d T_root_hand;
  model.fk(q, T_root_hand);
  const Eigen::Matrix3d R_root_sensor = T_root_hand.linear() * model.T_hand_sensor().linear();
  return R_root_sensor.transpose() * model.spec().gravity_root;
}

namespace {

// Heights (along -gravity) of the palm, the sensor and the extra points at q.
struct HeightCheck {
  const ArmModel& model;
  std::vector<Eigen::Vector3d> points_hand;  // [0] palm origin, [1] sensor origin, then extras
  std::vector<double> bound_m;               // per point
  Eigen::Vector3d up;

  HeightCheck(const ArmModel& m, std::span<const Eigen::Vector3d> extra) : model(m) {
    up = -m.spec().gravity_root.normalized();
    points_hand.push_back(Eigen::Vector3d::Zero());
    points_hand.push_back(m.T_hand_sensor().translation());
    for (const auto& p : extra) points_hand.push_back(p);
  }
  double height(const Eigen::Isometry3d& T_root_hand, std::size_t k) const {
    return up.dot(T_root_hand * points_hand[k]);
  }
  Eigen::Vector3d p_start = Eigen::Vector3d::Zero();
  double max_horizontal_m = 0.0;

  double side = 0.0;  // +1 left arm, -1 right arm, 0 no mid-plane bound
  double midline_margin_m = 0.0;
  std::vector<double> mid_bound_m;  // per point: distance to the mid-plane it must keep

  void set_bounds(const JointVec& q_start, double max_drop_m, double max_horizontal, double midline_margin) {
    Eigen::Isometry3d T;
    model.fk(q_start, T);
    p_start = T.translation();
    max_horizontal_m = max_horizontal;
    midline_margin_m = midline_margin;
    side = midline_margin >= 0.0 && std::abs(p_start.y()) > midline_margin ? (p_start.y() > 0.0 ? 1.0 : -1.0) : 0.0;
    bound_m.clear();
    for (std::size_t k = 0; k < points_hand.size(); ++k) bound_m.push_back(height(T, k) - max_drop_m);
    // Never closer to the mid-plane than the margin, or than the point starts if that is closer.
    mid_bound_m.clear();
    for (std::size_t k = 0; k < points_hand.size(); ++k)
      mid_bound_m.push_back(std::min(midline_margin_m, side * (T * points_hand[k]).y()));
  }
  // Smallest margin above the bound over all points (negative: violated); the palm's sideways
  // excursion from its start counts as well (max_horizontal_m - distance).
  double clearance(const JointVec& q) const {
    Eigen::Isometry3d T;
    model.fk(q, T);
    double c = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < points_hand.size(); ++k) c = std::min(c, height(T, k) - bound_m[k]);
    const Eigen::Vector3d d = T.translation() - p_start;
    c = std::min(c, max_horizontal_m - (d - up * up.dot(d)).norm());
    if (side != 0.0) {
      for (std::size_t k = 0; k < points_hand.size(); ++k)
        c = std::min(c, side * (T * points_hand[k]).y() - mid_bound_m[k]);
    }
    return c;
  }
  double path_clearance(const JointVec& a, const JointVec& b, int checks) const {
    double c = std::numeric_limits<double>::infinity();
    for (int s = 0; s <= checks; ++s) {
      const double t = static_cast<double>(s) / std::max(1, checks);
      const JointVec q = a + t * (b - a);
      c = std::min(c, clearance(q));
    }
    return c;
  }
};

// The joint range minus the margin (the start may lie inside the margin: then up to the start).
double lim_min(const ArmModel& m, int i, const FtPoseSetParams& p) {
  return m.limits().q_min_rad[i] + p.joint_margin_rad;
}
double lim_max(const ArmModel& m, int i, const FtPoseSetParams& p) {
  return m.limits().q_max_rad[i] - p.joint_margin_rad;
}

bool inside_limits(const ArmModel& m, const JointVec& q, double margin) {
  const JointLimits& l = m.limits();
  for (int i = 0; i < m.n_joints(); ++i) {
    if (q[i] < l.q_min_rad[i] + margin - 1e-12 || q[i] > l.q_max_rad[i] - margin + 1e-12) return false;
  }
  return true;
}

std::string joints_text(const JointVec& q) {
  std::ostringstream o;
  o << "[";
  for (Eigen::Index i = 0; i < q.size(); ++i) o << (i ? ", " : "") << q[i];
  o << "]";
  return o.str();
}

}  // namespace

FtPoseSet generate_ft_poses(const ArmModel& model, const JointVec& q_start, const FtPoseSetParams& params,
                            std::span<const Eigen::Vector3d> check_points_hand) {
  const int n = model.n_joints();
  if (q_start.size() != n)
    throw ModelError("generate_ft_poses: q_start has " + std::to_string(q_start.size()) + " values, the arm " +
                     std::to_string(n) + " joints");
  if (n < 3) throw ModelError("generate_ft_poses: the arm needs at least 3 joints, has " + std::to_string(n));
  if (params.n_poses < 6 || params.n_poses > kFtMaxPoses) {
    throw ModelError("generate_ft_poses: n_poses must be in [6, " + std::to_string(kFtMaxPoses) + "], is " +
                     std::to_string(params.n_poses));
  }
  if (!inside_limits(model, q_start, 0.0))
    throw ModelError("generate_ft_poses: q_start " + joints_text(q_start) + " outside the joint limits");

  HeightCheck heights(model, check_points_hand);
  heights.set_bounds(q_start, params.max_drop_m, params.max_horizontal_m, params.midline_margin_m);

  // 1. Lift: the palm lift_m higher at the same sideways (root y) position, forward/back and
  //    orientation free: a 2-row minimum-norm step per iteration spreads the lift over all joints
  //    (holding the orientation as well folds the bent avatar elbows into joint 4's limit).
  FtPoseSet set;
  {
    Eigen::Isometry3d T0;
    model.fk(q_start, T0);
    const Eigen::Vector3d side_axis = Eigen::Vector3d::UnitY() - heights.up * heights.up.y();
    const Eigen::Vector2d goal(heights.up.dot(T0.translation()) + params.lift_m, side_axis.dot(T0.translation()));
    JointVec q = q_start;
    Jacobian J(6, n);
    double err = params.lift_m;
    for (int it = 0; it < 100; ++it) {
      Eigen::Isometry3d T;
      model.fk(q, T);
      model.jacobian_root(q, J);
      const Eigen::Vector2d e = goal - Eigen::Vector2d(heights.up.dot(T.translation()), side_axis.dot(T.translation()));
      err = e.norm();
      if (err < 1e-7) break;
      Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxJoints> A(2, n);
      for (int i = 0; i < n; ++i) {
        A(0, i) = heights.up.dot(J.block<3, 1>(0, i));
        A(1, i) = side_axis.dot(J.block<3, 1>(0, i));
      }
      Eigen::Matrix2d G = A * A.transpose();
      G.diagonal().array() += 1e-9;
      const JointVec dq = A.transpose() * G.ldlt().solve(e);
      q += dq;
      for (int i = 0; i < n; ++i) q[i] = std::clamp(q[i], lim_min(model, i, params), lim_max(model, i, params));
    }
    if (std::abs(err) > 1e-4 || !inside_limits(model, q, params.joint_margin_rad)) {
      throw ModelError("generate_ft_poses: cannot lift the hand by " + std::to_string(params.lift_m) + " m from " +
                       joints_text(q_start) + " inside the joint limits minus " +
                       std::to_string(params.joint_margin_rad) + " rad (position error " + std::to_string(err) +
                       " m); lower calibration.ft.lift_m");
    }
    set.q_lift = q;
  }
  if (heights.path_clearance(q_start, set.q_lift, params.path_checks) < 0.0) {
    throw ModelError("generate_ft_poses: the lift from " + joints_text(q_start) +
                     " leaves the safe region (height, sideways or mid-plane bound)");
  }

  // 2. Candidates: a grid over the last three joints around q_lift, inside limits minus margin.
  const JointLimits& lim = model.limits();
  constexpr std::array<int, 3> kSteps{5, 5, 7};
  struct Candidate {
    JointVec q;
    Eigen::Vector3d u;  // unit gravity direction in the sensor frame
  };
  std::vector<Candidate> cands;
  std::array<std::vector<double>, 3> values;
  for (int k = 0; k < 3; ++k) {
    const int j = n - 3 + k;
    const double lo = std::max(set.q_lift[j] - params.wrist_range_rad[static_cast<std::size_t>(k)],
                               lim.q_min_rad[j] + params.joint_margin_rad);
    const double hi = std::min(set.q_lift[j] + params.wrist_range_rad[static_cast<std::size_t>(k)],
                               lim.q_max_rad[j] - params.joint_margin_rad);
    const int steps = kSteps[static_cast<std::size_t>(k)];
    for (int s = 0; s < steps; ++s) values[static_cast<std::size_t>(k)].push_back(lo + (hi - lo) * s / (steps - 1));
    values[static_cast<std::size_t>(k)].push_back(set.q_lift[j]);
  }
  for (double a : values[0]) {
    for (double b : values[1]) {
      for (double c : values[2]) {
        JointVec q = set.q_lift;
        q[n - 3] = a;
        q[n - 2] = b;
        q[n - 1] = c;
        if (!inside_limits(model, q, params.joint_margin_rad * 0.999) || heights.clearance(q) < 0.0) continue;
        cands.push_back({q, gravity_in_sensor_at(model, q).normalized()});
      }
    }
  }
  if (static_cast<int>(cands.size()) < params.n_poses) {
    throw ModelError("generate_ft_poses: only " + std::to_string(cands.size()) +
                     " wrist configurations keep the hand above the bound; " +
                     "raise calibration.ft.lift_m or the wrist ranges");
  }

  // 3. Farthest-point sampling of the gravity directions, starting at q_lift itself.
  std::vector<int> chosen;
  std::vector<double> min_angle(cands.size(), std::numeric_limits<double>::infinity());
  int first = 0;
  for (std::size_t i = 0; i < cands.size(); ++i) {
    if ((cands[i].q - set.q_lift).norm() < 1e-12) first = static_cast<int>(i);
  }
  chosen.push_back(first);
  while (static_cast<int>(chosen.size()) < params.n_poses) {
    const Eigen::Vector3d& u_last = cands[static_cast<std::size_t>(chosen.back())].u;
    int best = -1;
    double best_angle = -1.0;
    for (std::size_t i = 0; i < cands.size(); ++i) {
      const double ang = std::acos(std::clamp(cands[i].u.dot(u_last), -1.0, 1.0));
      min_angle[i] = std::min(min_angle[i], ang);
      if (min_angle[i] > best_angle) {
        best_angle = min_angle[i];
        best = static_cast<int>(i);
      }
    }
    if (best < 0 || best_angle <= 1e-9) break;
    chosen.push_back(best);
  }

  // 4. Visiting order: nearest neighbour in joint space from q_lift. A straight joint-space segment
  //    that dips below the bound is replaced by the shortest chain of safe segments through the
  //    other candidates (breadth-first search; node 0 is q_lift), so every move is checked.
  std::vector<const JointVec*> nodes{&set.q_lift};
  for (const auto& c : cands) nodes.push_back(&c.q);
  std::map<std::pair<int, int>, bool> edge_cache;
  auto safe = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    const auto it = edge_cache.find(key);
    if (it != edge_cache.end()) return it->second;
    const bool ok = heights.path_clearance(*nodes[static_cast<std::size_t>(a)], *nodes[static_cast<std::size_t>(b)],
                                           params.path_checks) >= 0.0;
    edge_cache.emplace(key, ok);
    return ok;
  };
  // Intermediate nodes of a safe route a -> b (empty: direct); nullopt if there is none.
  auto route = [&](int a, int b) -> std::optional<std::vector<int>> {
    if (safe(a, b)) return std::vector<int>{};
    std::vector<int> parent(nodes.size(), -2);
    std::vector<int> frontier{a};
    parent[static_cast<std::size_t>(a)] = -1;
    while (!frontier.empty()) {
      std::vector<int> next;
      for (int u : frontier) {
        for (int v = 0; v < static_cast<int>(nodes.size()); ++v) {
          if (parent[static_cast<std::size_t>(v)] != -2 || !safe(u, v)) continue;
          parent[static_cast<std::size_t>(v)] = u;
          if (v == b) {
            std::vector<int> via;
            for (int w = parent[static_cast<std::size_t>(b)]; w != a; w = parent[static_cast<std::size_t>(w)])
              via.push_back(w);
            std::reverse(via.begin(), via.end());
            return via;
          }
          next.push_back(v);
        }
      }
      frontier = std::move(next);
    }
    return std::nullopt;
  };
  auto node_of = [&](int chosen_index) { return chosen[static_cast<std::size_t>(chosen_index)] + 1; };
  std::vector<bool> used(chosen.size(), false);
  int at = 0;  // q_lift
  for (std::size_t step = 0; step < chosen.size(); ++step) {
    // Nearest unused pose reachable by a straight safe segment; else the nearest routable one.
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    bool best_direct = false;
    std::optional<std::vector<int>> best_route;
    for (std::size_t k = 0; k < chosen.size(); ++k) {
      if (used[k]) continue;
      const int v = node_of(static_cast<int>(k));
      const double d =
          (*nodes[static_cast<std::size_t>(v)] - *nodes[static_cast<std::size_t>(at)]).cwiseAbs().maxCoeff();
      const bool direct = safe(at, v);
      if ((direct && !best_direct) || (direct == best_direct && d < best_d)) {
        best = static_cast<int>(k);
        best_d = d;
        best_direct = direct;
      }
    }
    if (best_direct) {
      best_route = std::vector<int>{};
    } else {
      best_route = route(at, node_of(best));
      if (!best_route)
        throw ModelError("generate_ft_poses: no safe joint-space path to " +
                         joints_text(*nodes[static_cast<std::size_t>(node_of(best))]));
    }
    used[static_cast<std::size_t>(best)] = true;
    std::vector<JointVec> via;
    for (int w : *best_route) via.push_back(*nodes[static_cast<std::size_t>(w)]);
    set.via.push_back(via);
    at = node_of(best);
    set.poses.push_back(*nodes[static_cast<std::size_t>(at)]);
  }
  {
    const auto back = route(at, 0);
    if (!back)
      throw ModelError("generate_ft_poses: no safe joint-space path back from " + joints_text(set.poses.back()));
    for (int w : *back) set.via_back.push_back(*nodes[static_cast<std::size_t>(w)]);
  }
  // Clearance over every segment actually travelled.
  double clearance = heights.path_clearance(q_start, set.q_lift, params.path_checks);
  JointVec prev = set.q_lift;
  auto travel = [&](const JointVec& q) {
    clearance = std::min(clearance, heights.path_clearance(prev, q, params.path_checks));
    prev = q;
  };
  for (std::size_t i = 0; i < set.poses.size(); ++i) {
    for (const JointVec& v : set.via[i]) travel(v);
    travel(set.poses[i]);
  }
  for (const JointVec& v : set.via_back) travel(v);
  travel(set.q_lift);
  set.min_clearance_m = clearance;

  // Quality of the set as the solver will see it (unit load, no bias: only the geometry matters).
  std::vector<FtPoseMeasurement> m;
  m.reserve(chosen.size());
  for (int idx : chosen)
    m.push_back({gravity_in_sensor_at(model, cands[static_cast<std::size_t>(idx)].q), Vector6::Zero()});
  FtSolveLimits any;
  any.max_condition = std::numeric_limits<double>::infinity();
  any.min_direction_spread_rad = 0.0;
  any.max_mass_kg = std::numeric_limits<double>::infinity();
  const FtSolveResult r = solve_ft_calibration(m, any);
  set.direction_spread_rad = r.direction_spread_rad;
  set.condition = r.condition;
  return set;
}

namespace {
Eigen::Isometry3d to_iso(const urdf::Pose& p) {
  double x = 0, y = 0, z = 0, w = 1;
  p.rotation.getQuaternion(x, y, z, w);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return T;
}
}  // namespace

std::vector<Eigen::Vector3d> tool_check_points(const ArmModel& model) {
  const ArmModelSpec& spec = model.spec();
  const std::string ft_link = spec.ft_link.empty() ? spec.tip_link : spec.ft_link;
  const ParsedUrdf parsed = parse_urdf_to_kdl(spec.urdf_path);
  const urdf::LinkConstSharedPtr root = parsed.model->getLink(ft_link);
  if (!root) throw ModelError(spec.urdf_path + ": ft_link '" + ft_link + "' not found");
  std::vector<Eigen::Vector3d> points;
  // Depth-first over the links below ft_link, T_sensor_link composed on the way.
  std::vector<std::pair<urdf::LinkConstSharedPtr, Eigen::Isometry3d>> stack{{root, Eigen::Isometry3d::Identity()}};
  while (!stack.empty()) {
    const auto [link, T_sensor_link] = stack.back();
    stack.pop_back();
    if (link != root) {
      for (const auto& col : link->collision_array) {
        if (!col || !col->geometry) continue;
        Eigen::Vector3d half = Eigen::Vector3d::Zero();
        switch (col->geometry->type) {
          case urdf::Geometry::BOX: {
            const auto& b = static_cast<const urdf::Box&>(*col->geometry);
            half = 0.5 * Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
            break;
          }
          case urdf::Geometry::CYLINDER: {
            const auto& c = static_cast<const urdf::Cylinder&>(*col->geometry);
            half = Eigen::Vector3d(c.radius, c.radius, 0.5 * c.length);
            break;
          }
          case urdf::Geometry::SPHERE: {
            const auto& sp = static_cast<const urdf::Sphere&>(*col->geometry);
            half = Eigen::Vector3d::Constant(sp.radius);
            break;
          }
          default:
            continue;  // meshes: no primitive to bound
        }
        const Eigen::Isometry3d T_hand_geom = model.T_hand_sensor() * T_sensor_link * to_iso(col->origin);
        for (int a : {-1, 1}) {
          for (int b : {-1, 1}) {
            for (int c : {-1, 1})
              points.push_back(T_hand_geom * Eigen::Vector3d(a * half.x(), b * half.y(), c * half.z()));
          }
        }
      }
    }
    for (const auto& child : link->child_links) {
      const auto& j = child->parent_joint;
      stack.emplace_back(child, T_sensor_link * to_iso(j->parent_to_joint_origin_transform));
    }
  }
  return points;
}

}  // namespace telemand::rt
