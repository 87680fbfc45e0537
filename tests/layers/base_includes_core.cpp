// Must NOT compile: the base layer does not link the layer of this header (CMakeLists.txt).
#include "hybridlearn/core/batch.hpp"
