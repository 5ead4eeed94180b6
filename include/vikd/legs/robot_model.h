// Transitional: RobotModel moved to vikd/robot/robot_model.h.
#pragma once
#include "vikd/robot/robot_model.h"
