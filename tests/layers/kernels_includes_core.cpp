// Must NOT compile: the kernels layer does not link the layer of this header (CMakeLists.txt).
#include "hybridlearn/core/batch.hpp"
