// Registers the bullet_pa10 robot backend (implementation: bullet_pa10.hpp).
#include <calfree/plugin.hpp>

#include "bullet_pa10.hpp"

CALFREE_REGISTER_ROBOT(calfree::bullet_pa10::BulletPa10, "bullet_pa10", "1.0.0",
                       "simulated Mitsubishi PA-10 (Bullet, any serial URDF arm): tip moves with "
                       "the tool orientation held")
