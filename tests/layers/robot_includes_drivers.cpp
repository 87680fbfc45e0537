// Must NOT compile: the robot layer does not link the layer of this header (CMakeLists.txt).
#include "hybridlearn/drivers/trainer.hpp"
