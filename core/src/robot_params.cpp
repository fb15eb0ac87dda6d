#include "sc/core/robot_params.h"
// Plain data: this translation unit keeps the static library non-empty until the models land.
