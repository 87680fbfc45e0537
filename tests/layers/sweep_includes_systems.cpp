// Must compile: the sweep layer sees the layers below it (the control for the two that must fail).
#include "hybridlearn/systems/brockett.hpp"
