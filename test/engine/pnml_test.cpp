#include "gannet/engine/pnml.hpp"
#include <gtest/gtest.h>
