// Must compile: the drivers layer links this header's layer (the control for the probes that must fail).
#include "hybridlearn/integrators/factory.hpp"
