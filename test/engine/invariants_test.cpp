#include "gannet/engine/invariants.hpp"
#include <gtest/gtest.h>
