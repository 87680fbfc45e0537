// Must NOT compile: the systems layer does not see the sweep layer's headers (CMakeLists.txt).
#include "hybridlearn/sweep/config.hpp"
