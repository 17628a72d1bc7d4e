#include "cfg/cfg.h"

namespace bvhfit {}  // implementation pending
