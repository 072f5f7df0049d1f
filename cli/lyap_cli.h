#pragma once
// The `lyap` command-line front end. A user's own front end registers its systems and calls
// RunLyapCli (docs/adding-a-system.md).
#include "core/systems/system_registry.h"

namespace lyap {

// Exit codes: 0 success (certified), 1 bad input or failure (message on stderr), 2 usage
// error, 3 ran to completion but the model is not certified, 130 interrupted (SIGINT/SIGTERM;
// outputs left as they were).
int RunLyapCli(const SystemRegistry& registry, int argc, char** argv);

}  // namespace lyap
