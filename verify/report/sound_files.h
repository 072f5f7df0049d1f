#pragma once
// The sound verifier's files: the certificate JSON, and the box list that lets the
// proof be replayed (`lyap verify --replay BOXES`), with the model's hash so a list is never
// replayed against other weights.
#include <filesystem>
#include <istream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/model/model.h"
#include "verify/sound/sound_certificate.h"

namespace lyap {

nlohmann::json SoundCertificateJson(const Model& model, const SoundCertificate& cert,
                                    const SoundCertificateOptions& options);

// What a box list records besides its leaves.
struct ProofBoxesHeader {
  std::string model_hash, system;
  double rho = 0.0;
  SoundVerifierOptions options;  // ball_radius, initial_cells, mean_value, min_half_width
};
// Written atomically. Throws on I/O errors.
void WriteProofBoxes(const std::filesystem::path& path, const ProofBoxesHeader& header,
                     const std::vector<ProofLeaf>& leaves);
// Throws InputError with the line number on a malformed file.
std::vector<ProofLeaf> ReadProofBoxes(const std::filesystem::path& path, ProofBoxesHeader& header);
// The same from a stream named `name` in messages; `bytes` (its size, 0 when unknown) bounds
// the leaf count a header may promise.
std::vector<ProofLeaf> ParseProofBoxes(std::istream& in, const std::string& name, int64_t bytes,
                                       ProofBoxesHeader& header);

}  // namespace lyap
