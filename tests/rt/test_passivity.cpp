// The passivity observer and controller (rt/passivity.hpp, docs/control.md "Passivity") against
// hand-worked values: energy sums of a made-up power sequence, the controller's gain for a known
// excess (alpha = E / (v^2 T)), a spring pushed at constant speed (1/2 k x^2), the bound under a
// lost and a reordered record, the rate limit and the drift correction.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <vector>

#include "telemand/rt/passivity.hpp"

using namespace telemand::rt;

namespace {

constexpr double kDt = 1e-3;

Vector6 trans(double x, double y = 0.0, double z = 0.0) {
  Vector6 v = Vector6::Zero();
  v.head<3>() << x, y, z;
  return v;
}

}  // namespace

TEST(Passivity, ObserverSumsPowerPerDirection) {
  // +2 W, -1 W, +3 W, -4 W, 0 W for 1 ms each: in = (2 + 3) mJ, out = (1 + 4) mJ.
  PortEnergies e;
  for (double p : {2.0, -1.0, 3.0, -4.0, 0.0}) observe_power(e, p, kDt);
  EXPECT_NEAR(e.in_J, 5e-3, 1e-15);
  EXPECT_NEAR(e.out_J, 5e-3, 1e-15);
  observe_power(e, std::nan(""), kDt);  // skipped
  EXPECT_NEAR(e.in_J, 5e-3, 1e-15);
  // Observed: the partner put in 7 mJ: 7 - 5 = 2 mJ left for this port.
  receive_totals(e, 7e-3, 1e-3);
  EXPECT_NEAR(e.observed_J(), 2e-3, 1e-15);
}

TEST(Passivity, ReceivedTotalsOnlyGrow) {
  PortEnergies e;
  receive_totals(e, 5.0, 1.0);
  receive_totals(e, 3.0, 0.5);  // a late (reordered) record: older, smaller totals
  EXPECT_EQ(e.remote_in_J, 5.0);
  EXPECT_EQ(e.remote_out_J, 1.0);
  receive_totals(e, std::nan(""), std::numeric_limits<double>::infinity());
  EXPECT_EQ(e.remote_in_J, 5.0);
  EXPECT_EQ(e.remote_out_J, 1.0);
  receive_totals(e, 6.0, 2.0);
  EXPECT_EQ(e.remote_in_J, 6.0);
  EXPECT_EQ(e.remote_out_J, 2.0);
}

TEST(Passivity, DampingForAKnownExcess) {
  // Observed 0.2 mJ before the cycle; the channel's force F = 3 N along the hand's v = 0.1 m/s
  // would put out 0.3 W * 1 ms = 0.3 mJ: excess E = 0.1 mJ. alpha = E / (v^2 T) = 1e-4 / (0.01 *
  // 1e-3) = 10 Ns/m, and F' = 3 - 10 * 0.1 = 2 N puts out exactly 0.2 mJ: observed 0 after.
  PortEnergies e;
  e.remote_in_J = 1.0002;
  e.out_J = 1.0;
  const double alpha = passivity_gain(e, 3.0 * 0.1, 0.1 * 0.1, true, 1000.0, 1000.0, kDt);
  EXPECT_NEAR(alpha, 10.0, 1e-6);
  const double F_out = 3.0 - alpha * 0.1;
  observe_power(e, -F_out * 0.1, kDt);
  EXPECT_NEAR(e.observed_J(), 0.0, 1e-12);

  // The same excess on the avatar's admittance: F = -20 N against the goal's v = 0.01 m/s puts
  // out 0.2 W -> 0.2 mJ; observed 0.1 mJ: E = 0.1 mJ, beta = E / (F^2 T) = 1e-4 / (400 * 1e-3) =
  // 2.5e-4 m/(N s): v' = 0.01 + 2.5e-4 * (-20) = 0.005 m/s puts out 0.1 mJ.
  PortEnergies a;
  a.remote_in_J = 1e-4;
  const double beta = passivity_gain(a, 20.0 * 0.01, 400.0, true, 1.0, 1.0, kDt);
  EXPECT_NEAR(beta, 2.5e-4, 1e-12);
  observe_power(a, -20.0 * (0.01 + beta * -20.0), kDt);
  EXPECT_NEAR(a.observed_J(), 0.0, 1e-12);
}

TEST(Passivity, GainIsBoundedRateLimitedAndNeverBeyondTheOutput) {
  PortEnergies e;
  e.out_J = 1.0;  // 1 J of backlog
  // Exact gain would be huge; the port's whole output (F v = 0.3 W) caps it at F/v = 30 Ns/m,
  // the bound 40 does not bite; a step of 5 per cycle reaches 30 in six cycles.
  double g = 0.0;
  for (int k = 1; k <= 6; ++k) {
    g = passivity_gain(e, 0.3, 0.01, true, 40.0, 5.0, kDt);
    EXPECT_NEAR(g, std::min(30.0, 5.0 * k), 1e-12) << k;
  }
  // A bound of 12 below the gain in use: approached at the step, never jumped to.
  EXPECT_NEAR(passivity_gain(e, 0.3, 0.01, true, 12.0, 5.0, kDt), 25.0, 1e-12);
  EXPECT_NEAR(passivity_gain(e, 0.3, 0.01, true, 12.0, 5.0, kDt), 20.0, 1e-12);
  // Disabled: back to 0 at the step.
  EXPECT_NEAR(passivity_gain(e, 0.3, 0.01, false, 12.0, 5.0, kDt), 15.0, 1e-12);
  // No output predicted (moving against the force): no damping wanted.
  EXPECT_NEAR(passivity_gain(e, -0.3, 0.01, true, 40.0, 100.0, kDt), 0.0, 1e-12);
}

TEST(Passivity, SpringPushedAtConstantSpeedStoresHalfKxSquared) {
  // The operator pushes a felt spring k = 500 N/m at v = 0.05 m/s for 1 s (x = 5 cm): the force
  // on the hand F = -k x opposes the motion, power into the channel -F v = k x v, energy in
  // = 1/2 k x^2 = 0.625 J. The avatar's goal moves the same way into the same spring (F = -k x on
  // the hand): energy out at the avatar = 0.625 J. Rectangle rule with x at the cycle's start:
  // sum_{n<N} k v^2 n T^2 = 1/2 k v^2 T^2 N (N - 1), a factor (N - 1) / N = 0.999 of the integral.
  const double k = 500.0, v = 0.05;
  const int N = 1000;
  PassivityParams off;  // observer only
  PassivityLayer op, av;
  op.configure(off, kDt);
  av.configure(off, kDt);
  for (int n = 0; n < N; ++n) {
    const double x = v * n * kDt;
    op.operator_update(trans(-k * x), trans(-k * x), trans(v), 1.0);
    const Vector6 V = av.avatar_goal_twist(trans(v));
    EXPECT_EQ(V, trans(v));  // the layer off leaves the goal twist exactly
    av.avatar_update(trans(-k * x), trans(v));
  }
  const double x = v * N * kDt;
  const double stored = 0.5 * k * x * x * (N - 1.0) / N;
  EXPECT_NEAR(0.5 * k * x * x, 0.625, 1e-12);
  EXPECT_NEAR(op.part(0).in_J, stored, 1e-9);
  EXPECT_NEAR(op.part(0).out_J, 0.0, 1e-15);
  EXPECT_NEAR(av.part(0).out_J, stored, 1e-9);
  EXPECT_NEAR(av.part(0).in_J, 0.0, 1e-15);
  EXPECT_EQ(op.part(1).in_J + op.part(1).out_J, 0.0);  // no rotation
  EXPECT_EQ(op.operator_damping(), Vector6::Zero());
}

namespace {

// The avatar pushes a spring (k, speed v) with the operator's energy arriving `delay` cycles
// late (the operator's totals from the same spring: 1/2 k x^2 with x the goal's position one
// delay earlier); records listed in `lost` never arrive, the record of cycle `late_at` arrives
// `late_by` cycles after its successors. Returns the smallest observed energy of the run.
double run_delayed_spring(bool enabled, int delay, const std::vector<int>& lost, int late_at, int late_by,
                          double* drift_out = nullptr) {
  const double k = 2000.0, v = 0.05;
  PassivityParams p;
  p.enabled = enabled;
  p.admittance_max_m_Ns = 1.0;  // large bound, fast ramp: the bound check, not the tuning
  p.ramp_s = 1e-3;
  p.drift_max_m = 1.0;
  PassivityLayer av;
  av.configure(p, kDt);
  std::deque<std::pair<int, double>> wire;  // (cycle sent, operator's in_J)
  double op_in = 0.0, x = 0.0, x_goal_cmd = 0.0, worst = 0.0;
  for (int n = 0; n < 1500; ++n) {
    // The operator: its hand at x_cmd feels the avatar's force (one delay old); energy in.
    x_goal_cmd = v * n * kDt;
    const int fb_n = std::max(0, n - delay);
    op_in += k * (v * fb_n * kDt) * v * kDt;
    if (std::find(lost.begin(), lost.end(), n) == lost.end()) wire.emplace_back(n, op_in);
    // Deliver the records due (sent `delay` cycles ago), the late one `late_by` later.
    for (auto it = wire.begin(); it != wire.end();) {
      const int due = it->first + delay + (it->first == late_at ? late_by : 0);
      if (due <= n) {
        const double in[2] = {it->second, 0.0}, out[2] = {0.0, 0.0};
        av.receive(in, out);
        it = wire.erase(it);
      } else {
        ++it;
      }
    }
    // The avatar hand follows its goal (command one delay old plus the PC's offset) exactly.
    const Vector6 V = av.avatar_goal_twist(trans(n >= delay ? v : 0.0));
    x += V[0] * kDt;
    av.avatar_update(trans(-k * x), trans(n >= delay ? v : 0.0));
    worst = std::min(worst, av.part(0).observed_J());
  }
  (void)x_goal_cmd;
  if (drift_out != nullptr) *drift_out = av.drift(0).norm();
  return worst;
}

}  // namespace

TEST(Passivity, DelayedSpringViolatesTheBoundWithoutTheController) {
  // 30 cycles of delay each way: the avatar puts out energy the operator's totals have not
  // yet covered, by about k v^2 T_delay t = 2000 * 0.0025 * 0.03 * 1.5 = 0.2 J at the end.
  EXPECT_LT(run_delayed_spring(false, 30, {}, -1, 0), -0.1);
}

TEST(Passivity, ControllerKeepsTheBoundUnderLossAndReordering) {
  // With the PC: every cycle's output is held to what the received totals cover. Bound: one
  // cycle's mismatch between the wrench the gain was chosen with and the wrench it acts on (the
  // spring's changes by k v T = 0.1 N per cycle at v = 5 cm/s): k v^2 T^2 = 5 uJ.
  const double eps = 1e-5;
  EXPECT_GE(run_delayed_spring(true, 30, {}, -1, 0), -eps);
  // A lost record (the next one carries the total) and a reordered one (arrives 5 cycles after
  // its successors: ignored, the larger total is kept).
  EXPECT_GE(run_delayed_spring(true, 30, {400, 401, 402, 900}, 700, 5), -eps);
}

TEST(Passivity, DriftReturnsAtTheBoundedRateWhenEnergyAllows) {
  PassivityParams p;
  p.enabled = true;
  p.drift_rate_m_s = 0.02;
  PassivityLayer av;
  av.configure(p, kDt);
  // Make an offset: excess at the avatar with a steady wrench and no partner energy.
  for (int n = 0; n < 200; ++n) {
    av.avatar_goal_twist(trans(0.01));
    av.avatar_update(trans(-10.0), trans(0.01));
  }
  const double d0 = av.drift(0).norm();
  ASSERT_GT(d0, 1e-4);
  // Plenty of partner energy, the goal still (v = 0), the same wrench: the offset returns toward
  // the command at 0.02 m/s = 20 um per cycle, never faster, and the twist is the correction.
  const double in[2] = {100.0, 100.0}, out[2] = {0.0, 0.0};
  av.receive(in, out);
  double prev = d0;
  int cycles = 0;
  while (av.drift(0).norm() > 0.0 && cycles < 100000) {
    const Vector6 V = av.avatar_goal_twist(Vector6::Zero());
    const double d = av.drift(0).norm();
    EXPECT_LE(prev - d, 0.02 * kDt + 1e-12);
    EXPECT_LE(V.head<3>().norm(), 0.02 + 1e-9);
    av.avatar_update(trans(-10.0), Vector6::Zero());
    prev = d;
    ++cycles;
  }
  // d0 / (20 um) cycles, plus the few the PC's gain takes to ramp down (it still yields at first).
  EXPECT_NEAR(cycles, std::ceil(d0 / (0.02 * kDt)), 5.0);
  EXPECT_EQ(av.drift(0).norm(), 0.0);
}

TEST(Passivity, NoDriftCorrectionWithoutEnergy) {
  PassivityParams p;
  p.enabled = true;
  PassivityLayer av;
  av.configure(p, kDt);
  for (int n = 0; n < 200; ++n) {
    av.avatar_goal_twist(trans(0.01));
    av.avatar_update(trans(-10.0), trans(0.01));
  }
  const double d0 = av.drift(0).norm();
  // No partner energy: returning onto the command (into the wrench) would draw energy: held.
  for (int n = 0; n < 100; ++n) {
    av.avatar_goal_twist(Vector6::Zero());
    av.avatar_update(trans(-10.0), Vector6::Zero());
  }
  EXPECT_GE(av.drift(0).norm(), d0 - 1e-12);
}

TEST(Passivity, SwitchOnActsOnlyOnExcessAfterIt) {
  PassivityParams p;
  PassivityLayer op;
  op.configure(p, kDt);
  // 1 s of output with nothing received: observed -0.3 J, no damping while off.
  for (int n = 0; n < 1000; ++n) op.operator_update(trans(3.0), trans(3.0), trans(0.1), 1.0);
  EXPECT_NEAR(op.part(0).observed_J(), -0.3, 1e-9);
  EXPECT_EQ(op.part(0).gain, 0.0);
  p.enabled = true;
  op.set_params(p);
  EXPECT_NEAR(op.part(0).baseline_J, -0.3, 1e-9);
  // From here the output is held to the partner's new energy: with none, the damping rises to
  // cancel the output (alpha -> F / v = 30 Ns/m) at the ramp (40 Ns/m per 50 ms: 0.8 per cycle).
  double last = 0.0;
  for (int n = 0; n < 100; ++n) {
    op.operator_update(trans(3.0) + op.operator_damping(), trans(3.0), trans(0.1), 1.0);
    EXPECT_LE(op.part(0).gain - last, 0.8 + 1e-12);
    last = op.part(0).gain;
  }
  EXPECT_NEAR(op.part(0).gain, 30.0, 1e-9);
  EXPECT_NEAR(op.operator_damping()[0], -3.0, 1e-9);
}
