#include "gannet/engine/analyser.hpp"
#include <gtest/gtest.h>
