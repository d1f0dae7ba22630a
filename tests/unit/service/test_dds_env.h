#pragma once

// Loopback-only Cyclone DDS configuration for tests: one domain id
// per test binary so parallel ctest runs do not see each other.
#include <cstdlib>
#include <string>

namespace stamo::service::testing {

inline std::string loopback_config() {
  return "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/>"
         "</Interfaces></General><Discovery><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>"
         "<LeaseDuration>1s</LeaseDuration></Discovery><Internal><SPDPResponseMaxDelay>20ms</SPDPResponseMaxDelay>"
         "</Internal></Domain></CycloneDDS>";
}

/// Sets CYCLONEDDS_URI for this process (before any participant exists).
inline void use_loopback_dds() { setenv("CYCLONEDDS_URI", loopback_config().c_str(), 1); }

}  // namespace stamo::service::testing
