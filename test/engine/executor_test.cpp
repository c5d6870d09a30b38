#include "gannet/engine/executor.hpp"
#include <gtest/gtest.h>
