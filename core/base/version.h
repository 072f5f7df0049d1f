#pragma once
// The version and git revision lyap was built from (written into every certificate).

namespace lyap {

const char* LyapVersion();
const char* LyapGitRevision();

}  // namespace lyap
