#include "src/rig.h"

namespace bvhfit {}  // implementation pending
