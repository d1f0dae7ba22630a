// How far past a deadline a test lets a reply arrive.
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

/// The latest a reply to a request with this deadline may arrive, in ms.
constexpr double latest_reply_ms(double deadline_ms) { return deadline_ms * (1.0 + 0.2 * kOvershootScale); }

}  // namespace stamo
