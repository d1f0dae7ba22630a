// How far past a deadline a test lets a reply arrive: at the service and at the client.
#pragma once

namespace stamo {

/// The service promises an answer within 20% past a request's deadline; the release build's tests
/// assert exactly that. A sanitizer build (ASan + UBSan, the proof run) runs the same code 2-3x
/// slower, so its tests allow three times the overshoot: they are there to find memory and
/// undefined-behaviour errors on the deadline paths, and the release run holds the 20%.
#ifdef STAMO_SANITIZED
inline constexpr double kOvershootScale = 3.0;
#else
inline constexpr double kOvershootScale = 1.0;
#endif

/// The latest the service may answer a request with this deadline, in ms from the request's arrival
/// (the reply's service_ms: the budget is counted from arrival, docs/service.md).
constexpr double latest_reply_ms(double deadline_ms) { return deadline_ms * (1.0 + 0.2 * kOvershootScale); }

/// The latest the client may see that reply, in ms from its send: the service's part plus the
/// transport both ways, which on a loaded 2-core machine has taken 100 ms and more (a gross check:
/// a reply that only a re-send fetched, or a deadline not enforced, lands far beyond it).
constexpr double latest_round_trip_ms(double deadline_ms) { return 2.0 * deadline_ms; }

}  // namespace stamo
