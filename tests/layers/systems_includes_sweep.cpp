// Must NOT compile: the systems layer does not link the layer of this header (CMakeLists.txt).
#include "hybridlearn/sweep/config.hpp"
