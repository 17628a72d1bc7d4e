#include "solver/solve.h"

namespace bvhfit {}  // implementation pending
