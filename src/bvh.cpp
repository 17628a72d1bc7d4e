#include "src/bvh.h"

namespace bvhfit {}  // implementation pending
