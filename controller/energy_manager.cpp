#include "controller/energy_manager.h"
