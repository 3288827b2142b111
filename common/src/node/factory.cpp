#include "teleop/node/factory.hpp"
// (filled in below once the plant/control APIs land)
