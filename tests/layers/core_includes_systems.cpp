// Must NOT compile: the core layer does not see the systems layer's headers (CMakeLists.txt).
#include "hybridlearn/systems/brockett.hpp"
