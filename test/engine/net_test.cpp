#include "gannet/engine/net.hpp"
#include <gtest/gtest.h>
