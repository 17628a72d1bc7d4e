#include "cfg/apply.h"

namespace bvhfit {}  // implementation pending
