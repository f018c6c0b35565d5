// Internal: a plain sequential Gibbs sampler with annealing over mrf::Problem (thesis 2.9,
// 4.4.1), used by the classifier until the production samplers are wired in.
#pragma once

#include <cstdint>
#include <span>

#include "terraind/pipeline/mrf/problem.hpp"

namespace terraind::terrain::detail {

/// alpha * E_f (eq. 4.4, 4.5) of every cell for Street, Rough, Obstacle (3 floats per cell,
/// in kSampledLabels order); 0 for cells without data.
void feature_energies(const mrf::Problem& p, std::span<float> energy);

/// Anneals `labels` (width * height, in/out): Fixed cells are set to Unknown and never
/// sampled. Returns the number of sweeps run.
int reference_gibbs(const mrf::Problem& p, std::span<const float> energy,
                    const mrf::Schedule& schedule, std::uint64_t seed, std::span<Terrain> labels);

}  // namespace terraind::terrain::detail
