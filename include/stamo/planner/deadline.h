#pragma once

#include <chrono>
#include <limits>

namespace stamo {

/// A point in (steady) time after which a planning call gives up, or none. A plain value: copy it
/// into every stage of a call; `expired()` costs one clock read.
class Deadline {
 public:
  using Clock = std::chrono::steady_clock;

  /// No deadline: never expires.
  Deadline() = default;
  /// `ms` milliseconds after `start`; ms <= 0 (or NaN) gives no deadline (PlanOptions::deadline_ms's 0).
  static Deadline after_ms(double ms, Clock::time_point start = Clock::now()) {
    Deadline d;
    if (ms > 0) {
      d.none_ = false;
      d.when_ = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(ms));
    }
    return d;
  }

  bool none() const { return none_; }
  /// Whether the deadline has passed (false without one).
  bool expired() const { return !none_ && Clock::now() >= when_; }
  /// Milliseconds left (negative once passed, +infinity without a deadline).
  double remaining_ms() const {
    if (none_) return std::numeric_limits<double>::infinity();
    return std::chrono::duration<double, std::milli>(when_ - Clock::now()).count();
  }
  /// Whether `ms` more milliseconds of work would still end before the deadline (always true without one).
  bool holds(double ms) const { return none_ || remaining_ms() >= ms; }

 private:
  bool none_ = true;
  Clock::time_point when_{};
};

}  // namespace stamo
