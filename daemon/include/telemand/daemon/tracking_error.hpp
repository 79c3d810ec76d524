// The avatar arm's tracking error for the run report (docs/report.md `translation_error_mm`,
// `rotation_error_deg`): the distance and the rotation angle between the operator's command and the
// avatar's palm over the cycles in state tracking, whole-run and split into free motion and contact
// by the wrist force. Realtime members: noexcept TELEMAND_NONBLOCKING (fixed-size storage).
#pragma once

#include <array>
#include <cstdint>

#include "telemand/shm/realtime.hpp"

namespace telemand::daemon {

/// An error distribution: 0.01-unit buckets up to 200 units (mm or degrees), exact mean and max.
struct ErrorStats {
  static constexpr int kBuckets = 20000;
  static constexpr double kBucket = 0.01;
  std::array<std::uint32_t, kBuckets + 1> counts{};
  std::uint64_t n = 0;
  double sum = 0.0, max = 0.0;
  /// Adds one value (non-finite values are ignored; values past the last bucket go into it).
  void record(double v) noexcept TELEMAND_NONBLOCKING;
  /// The smallest bucket upper edge below which a share q of the values lie (capped at max).
  double quantile(double q) const noexcept;
  double mean() const noexcept { return n ? sum / static_cast<double>(n) : 0.0; }
};

/// Translation (mm) and rotation (degrees) error of one set of cycles.
struct PoseErrorStats {
  ErrorStats translation_mm, rotation_deg;
};

/// The tracking error, whole-run and split into free motion and contact (docs/report.md "Free
/// motion and contact"): a tracking cycle counts as contact when the magnitude of the corrected
/// wrist force exceeds kContactForceN in any cycle within kHoldOffS before or after it (a window of
/// ±hold-off cycles around it, whatever the state of those cycles), otherwise as free motion. The
/// window is symmetric, so both transitions are assigned alike: the approach just before the first
/// touch and the release just after the last one count as contact. A cycle is judged once the
/// forces of the hold-off after it are known; the last hold-off of a run is judged, in totals(),
/// by the forces up to the run's end.
class TrackingErrorSplit {
 public:
  static constexpr double kContactForceN = 5.0;
  static constexpr double kHoldOffS = 0.1;
  static constexpr int kMaxHoldOffCycles = 1000;

  /// Setup: the cycle period (hold-off = round(kHoldOffS / dt_s) cycles, at most kMaxHoldOffCycles).
  explicit TrackingErrorSplit(double dt_s = 0.001) noexcept;

  /// One cycle: its wrist force magnitude (N) and, when `tracking`, its errors.
  void record(bool tracking, double translation_mm, double rotation_deg, double force_N) noexcept TELEMAND_NONBLOCKING;

  struct Totals {
    PoseErrorStats all, free, contact;
  };
  /// The statistics with the cycles not yet judged judged by the forces seen so far (not
  /// realtime: copies the histograms).
  Totals totals() const;
  int hold_off_cycles() const noexcept { return hold_off_; }

 private:
  struct Pending {
    bool tracking = false;
    double translation_mm = 0.0, rotation_deg = 0.0;
  };
  /// Cycle `c`'s pending entry into free or contact.
  void judge(const Pending& p, std::int64_t c, PoseErrorStats& free,
             PoseErrorStats& contact) const noexcept TELEMAND_NONBLOCKING;

  int hold_off_;
  std::int64_t cycle_ = 0;                                // cycles recorded
  std::int64_t last_over_ = -(1 << 30);                   // latest cycle whose force exceeded the threshold
  std::array<Pending, kMaxHoldOffCycles + 1> pending_{};  // cycle c at pending_[c % (hold_off_ + 1)]
  PoseErrorStats all_, free_, contact_;
};

}  // namespace telemand::daemon
