// Must NOT compile: the integrators layer does not link the layer of this header (CMakeLists.txt).
#include "hybridlearn/drivers/trainer.hpp"
