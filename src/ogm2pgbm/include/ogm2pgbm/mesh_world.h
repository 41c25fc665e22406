// A building as triangles in 3D (the scenario bench's world model made from the IFC itself), ray-cast with
// Embree. The simulated LiDAR casts its beams into it at its mounting height; each triangle says what it is
// made of, so the sensor model can treat glass differently from walls.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace ogm2pgbm {

// What a surface is made of, as far as a laser cares.
enum class Surface : uint8_t {
  kOpaque = 0,  // walls, furniture, anything diffuse: returns the beam
  kGlass = 1,   // window panes, curtain-wall plates, glass partitions: mostly transparent
};

// A mesh file that cannot be used; the message names the file and the problem.
class MeshLoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Where a ray meets the mesh first.
struct MeshHit {
  bool hit = false;
  double range = 0.0;          // m from the ray's origin
  double cos_incidence = 1.0;  // |cos| of the angle between the ray and the surface normal (1 = head-on)
  Surface surface = Surface::kOpaque;
};

// Triangles (world frame, metres) with a surface kind each. Thread-safe queries once constructed.
class MeshWorld {
 public:
  // `vertices` x, y, z per vertex; `triangles` three vertex indices each; `surfaces` one per triangle.
  // Throws std::invalid_argument for inconsistent sizes, indices out of range or non-finite vertices.
  MeshWorld(std::vector<double> vertices, std::vector<uint32_t> triangles, std::vector<Surface> surfaces);
  ~MeshWorld();
  MeshWorld(MeshWorld&&) noexcept;
  MeshWorld& operator=(MeshWorld&&) noexcept;
  MeshWorld(const MeshWorld&) = delete;
  MeshWorld& operator=(const MeshWorld&) = delete;

  // Reads a binary little-endian PLY: element vertex with float or double x, y, z; element face with a
  // list of 3 vertex indices and an optional uchar `surface` (0 opaque, 1 glass). Throws MeshLoadError.
  static MeshWorld loadPly(const std::string& path);

  // The first surface along origin + t * direction for t in (t_near, t_far); `direction` need not be unit
  // length (t is then in its units). Degenerate triangles never hit.
  MeshHit cast(const double origin[3], const double direction[3], double t_near, double t_far) const;

  size_t triangleCount() const { return surfaces_.size(); }
  size_t count(Surface s) const;
  // Lowest and highest z of the vertices.
  double zMin() const { return z_min_; }
  double zMax() const { return z_max_; }

 private:
  struct Scene;
  std::unique_ptr<Scene> scene_;
  std::vector<Surface> surfaces_;
  double z_min_ = 0.0, z_max_ = 0.0;
};

}  // namespace ogm2pgbm
