// Intensity profiles along surface normals and statistical profile models (Lamecker 2008, Sec.
// 5.3 and 5.5.4; the profile models of Cootes et al. that Sec. 5.3 describes).
//
// Sampling: a volume is read at world points (mm, LPS, the Image's origin, spacing and axis
// directions) by trilinear interpolation between voxel centres; a point outside the grid takes
// the value of the nearest border position (edge replication) and is reported as outside.
// A profile at a vertex x with unit outward normal u has N_p samples over the length L,
//   x_i = x + [(i - 1) / (N_p - 1) - 1/2] L u,  i = 1..N_p        (Sec. 5.5.4)
// so the first sample lies L/2 inside, the last L/2 outside, and the vertex is the centre.
// Vertex normals are the area-weighted means of the adjacent triangles' normals (triangles
// counter-clockwise seen from outside give outward normals).
//
// Profile models: for every landmark (mesh vertex) of corresponded training meshes, the mean
// and covariance of its training profiles (k samples each, spacing h). The search samples a
// longer profile (k + 2 s samples) and slides the model window over it: the offset whose
// window has the smallest Mahalanobis distance (g - mean)^T (C + r I)^-1 (g - mean) gives the
// displacement along the normal, offset x h. r (the ridge) keeps C invertible when there are
// fewer training images than samples; it is `ridge` times the mean variance of the landmark.
// Raw intensities are modelled (CT values are absolute; no per-profile normalisation).
//
// Modelling code: uses the heap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/result.h"
#include "core/status.h"
#include "geometry/vec3.h"
#include "image/image.h"

namespace ssm {

// World (mm) <-> continuous voxel index of a 3-D image.
class VoxelFrame {
 public:
  // kInvalidArgument when the image is not 3-D, is empty, or its axes are degenerate.
  Status init(const Image& image, Diagnostics& diag);
  geometry::Vec3d to_index(const geometry::Vec3d& world) const;
  geometry::Vec3d to_world(const geometry::Vec3d& index) const;

 private:
  double forward_[3][3] = {};  // column a = spacing[a] * axis[a]
  double inverse_[3][3] = {};
  geometry::Vec3d origin_;
};

// Trilinear value of channel 0 at `world`. `inside` (may be null) is false when the point lies
// outside the grid's voxel centres (the value then comes from the nearest border position).
double sample_trilinear(const Image& image, const VoxelFrame& frame, const geometry::Vec3d& world,
                        bool* inside = nullptr);

// Area-weighted vertex normals (unit; zero for a vertex without triangles). positions: 3m.
std::vector<geometry::Vec3d> vertex_normals(std::span<const float> positions,
                                            std::span<const uint32_t> triangles);

struct ProfileGeometry {
  double length = 50;  // L, mm
  int samples = 50;    // N_p >= 2
};

// The N_p samples of the profile at `point` along unit `normal` (eq. of Sec. 5.5.4) into `out`
// (N_p values). Returns the number of samples that lay outside the grid.
int sample_profile(const Image& image, const VoxelFrame& frame, const geometry::Vec3d& point,
                   const geometry::Vec3d& normal, const ProfileGeometry& geometry,
                   std::span<double> out);

// What a displacement rule decides on one profile: move the vertex offset_mm along its normal
// (negative: inward), with weight w (0: no move).
struct ProfileMove {
  double offset_mm = 0;
  double weight = 0;
};

// The offset of sample `index` (0-based) of a profile from its vertex (the eq. of Sec. 5.5.4).
inline double profile_sample_offset(const ProfileGeometry& geometry, int index) {
  return (static_cast<double>(index) / (geometry.samples - 1) - 0.5) * geometry.length;
}

// Alg. 5.1 step 2 for any rule: at every vertex with a normal, the profile along it, the rule's
// decision, displacements[v] = normal * (weight * offset) and weights[v] = weight (`weights`
// may be null); zero where the vertex has no normal. The caller checks `geometry`.
Status profile_displacements(const Image& image, std::span<const float> positions,
                             std::span<const uint32_t> triangles, const ProfileGeometry& geometry,
                             const std::function<ProfileMove(std::span<const double>)>& decide,
                             std::vector<geometry::Vec3d>* displacements,
                             std::vector<double>* weights, Diagnostics& diag);

struct ProfileModelOptions {
  int samples = 7;       // k, odd, samples per landmark profile (the vertex is the centre one)
  double spacing = 1.0;  // h, mm between samples
  double ridge = 0.05;   // r / mean variance
};

struct ProfileModel {
  int samples = 0;
  double spacing = 0;
  size_t landmarks = 0;
  std::vector<double> means;               // landmarks x k
  std::vector<double> inverse_covariance;  // landmarks x k x k, (C + r I)^-1
  size_t training_count = 0;
};

// One training case: an image and its corresponded mesh (positions 3m in world mm; all cases
// share m and `triangles`).
struct ProfileTrainingCase {
  const Image* image = nullptr;
  std::span<const float> positions;
};

// kInvalidArgument: no case, differing vertex counts, a null or non-3-D image, even or < 3
// samples, a non-positive spacing or negative ridge.
Status train_profile_model(std::span<const ProfileTrainingCase> cases,
                           std::span<const uint32_t> triangles, const ProfileModelOptions& options,
                           ProfileModel* out, Diagnostics& diag);

// Mahalanobis distance^2 of a profile (k values) to landmark `landmark`'s model.
double profile_mahalanobis(const ProfileModel& model, size_t landmark,
                           std::span<const double> profile);

struct ProfileSearchResult {
  std::vector<geometry::Vec3d> displacements;  // offset * h * normal per vertex
  std::vector<int> offsets;                    // best offset in [-s, s] per vertex
  std::vector<double> distances;               // its Mahalanobis distance^2
};

// For every vertex of `positions` (the model's m landmarks), the best of the 2 s + 1 offsets
// along its normal. kInvalidArgument when m differs from the model's or s < 0.
Status search_profiles(const ProfileModel& model, const Image& image,
                       std::span<const float> positions, std::span<const uint32_t> triangles,
                       int search_steps, ProfileSearchResult* out, Diagnostics& diag);

}  // namespace ssm
