#include <gtest/gtest.h>
#include "physics/physics_core.hpp"
TEST(Physics, Loads) { airhockey::physics::PhysicsCore core; }
