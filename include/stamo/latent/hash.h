#pragma once

// The content hashes of model bundles are the common layer's (SHA-256 file_hash); this
// header stays for code that included it from here.
#include "stamo/common/hash.h"
