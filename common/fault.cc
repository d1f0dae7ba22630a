#include "stamo/common/fault.h"

#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string>

namespace stamo {

void fault_point(std::string_view name) {
  const char* spec = std::getenv(kFaultEnvVar);
  if (!spec || !*spec) return;
  static std::mutex mutex;
  static std::map<std::string, long, std::less<>> hits;
  long hit = 0;
  {
    std::lock_guard lock(mutex);
    hit = ++hits[std::string(name)];
  }
  const std::string_view all(spec);
  size_t start = 0;
  while (start <= all.size()) {
    const size_t end = std::min(all.find(',', start), all.size());
    std::string_view item = all.substr(start, end - start);
    long want = 1;
    if (const size_t hash = item.find('#'); hash != std::string_view::npos) {
      want = std::strtol(std::string(item.substr(hash + 1)).c_str(), nullptr, 10);
      item = item.substr(0, hash);
    }
    if (item == name && hit == want) {
      std::fprintf(stderr, "stamo: fault injected at %.*s (hit %ld)\n", static_cast<int>(name.size()), name.data(),
                   hit);
      std::fflush(stderr);
      std::abort();
    }
    start = end + 1;
  }
}

}  // namespace stamo
