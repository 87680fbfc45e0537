#pragma once
// The stub Servo library of tests/robot/arduino_stub.hpp.
#include "../arduino_stub.hpp"
