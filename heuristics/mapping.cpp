#include "heuristics/mapping.h"

namespace bvhfit {}  // implementation pending
