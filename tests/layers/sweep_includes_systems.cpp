// Must compile: the sweep layer links this header's layer (the control for the probes that must fail).
#include "hybridlearn/systems/brockett.hpp"
