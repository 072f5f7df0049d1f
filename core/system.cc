#include "core/system.h"
