// Must NOT compile: the core layer does not link the layer of this header (CMakeLists.txt).
#include "hybridlearn/kernels/serpent.hpp"
