#include "ogm2pgbm/pbstream_validator.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <utility>

namespace ogm2pgbm {
namespace {

std::string str(const SubmapId& id) {
  return "submap (" + std::to_string(id.trajectory_id) + ", " + std::to_string(id.submap_index) + ")";
}
std::string str(const NodeId& id) {
  return "node (" + std::to_string(id.trajectory_id) + ", " + std::to_string(id.node_index) + ")";
}

// Collects findings per problem, so 1,531 nodes with the same problem make one line, not 1,531.
class Findings {
 public:
  explicit Findings(size_t max_listed) : max_listed_(max_listed) {}

  void add(bool is_error, const std::string& problem, const std::string& detail) {
    auto it = index_.find(problem);
    if (it == index_.end()) {
      it = index_.emplace(problem, entries_.size()).first;
      entries_.push_back({is_error, problem, {}, 0});
    }
    Entry& e = entries_[it->second];
    ++e.count;
    if (!detail.empty() && e.details.size() < max_listed_) e.details.push_back(detail);
  }
  void error(const std::string& problem, const std::string& detail) { add(true, problem, detail); }
  void warning(const std::string& problem, const std::string& detail) { add(false, problem, detail); }

  void into(ValidationReport* report) const {
    for (const Entry& e : entries_) {
      std::string line = e.problem;
      if (!e.details.empty()) {
        line += " (" + std::to_string(e.count) + "): ";
        for (size_t i = 0; i < e.details.size(); ++i) line += (i ? "; " : "") + e.details[i];
        if (e.count > e.details.size()) line += "; ... and " + std::to_string(e.count - e.details.size()) + " more";
      }
      (e.is_error ? report->errors : report->warnings).push_back(line);
    }
  }

 private:
  struct Entry {
    bool is_error;
    std::string problem;
    std::vector<std::string> details;
    size_t count;
  };
  size_t max_listed_;
  std::map<std::string, size_t> index_;
  std::vector<Entry> entries_;
};

bool finite(const Rigid3& t) {
  return t.translation.allFinite() && t.rotation.coeffs().allFinite();
}

void checkPose(const Rigid3& t, const std::string& what, const std::string& subject, const ValidationOptions& o,
               Findings* f) {
  if (!finite(t)) {
    f->error(what + " is not finite", subject);
    return;
  }
  const double norm = t.rotation.norm();
  if (std::abs(norm - 1.0) > o.quaternion_norm_tolerance)
    f->error(what + " rotation is not a unit quaternion (an all-zero quaternion is invalid)",
             subject + " has |q| = " + std::to_string(norm));
}

void checkGrid(const Submap& s, Findings* f) {
  const SubmapGrid& g = s.grid;
  const std::string id = str(s.id);
  if (!(g.resolution > 0.0) || !std::isfinite(g.resolution))
    f->error("grid resolution is not > 0", id + " has " + std::to_string(g.resolution));
  if (!std::isfinite(g.max_x) || !std::isfinite(g.max_y)) f->error("grid limits are not finite", id);
  if (g.num_x_cells < 0 || g.num_y_cells < 0)
    f->error("grid cell limits are negative", id + " has " + std::to_string(g.num_x_cells) + " x " +
                                                  std::to_string(g.num_y_cells));
  const uint64_t expected = g.num_x_cells > 0 && g.num_y_cells > 0
                                ? static_cast<uint64_t>(g.num_x_cells) * static_cast<uint64_t>(g.num_y_cells) : 0;
  if (g.cells.size() != expected)
    f->error("grid cells do not match num_x_cells * num_y_cells",
             id + " has " + std::to_string(g.cells.size()) + " values, expected " + std::to_string(expected));
  size_t marked = 0;
  for (uint16_t v : g.cells) marked += (v & kUpdateMarker) != 0;
  if (marked) f->error("grid values have bit 15 (the update marker) set", id + ": " + std::to_string(marked) + " cells");
  const bool box_empty = g.known_max_x < g.known_min_x || g.known_max_y < g.known_min_y;
  if (!box_empty && (g.known_min_x < 0 || g.known_min_y < 0 || g.known_max_x >= g.num_x_cells ||
                     g.known_max_y >= g.num_y_cells))
    f->error("known cells box is outside the grid",
             id + " box x " + std::to_string(g.known_min_x) + ".." + std::to_string(g.known_max_x) + ", y " +
                 std::to_string(g.known_min_y) + ".." + std::to_string(g.known_max_y) + " in " +
                 std::to_string(g.num_x_cells) + " x " + std::to_string(g.num_y_cells));
  if (!(g.min_correspondence_cost > 0.f && g.min_correspondence_cost < g.max_correspondence_cost &&
        g.max_correspondence_cost < 1.f))
    f->error("correspondence cost bounds are not 0 < min < max < 1",
             id + " has " + std::to_string(g.min_correspondence_cost) + " / " + std::to_string(g.max_correspondence_cost));
}

}  // namespace

std::string ValidationReport::toString() const {
  std::ostringstream out;
  for (const std::string& e : errors) out << "error: " << e << "\n";
  for (const std::string& w : warnings) out << "warning: " << w << "\n";
  if (errors.empty() && warnings.empty()) out << "no problems found\n";
  return out.str();
}

ValidationReport validate(const PoseGraphMap& map, const PbstreamReadInfo* info, const ValidationOptions& options) {
  Findings f(options.max_ids_listed);

  if (map.format_version != 1 && map.format_version != 2)
    f.error("unsupported serialization format version " + std::to_string(map.format_version) + " (expected 1 or 2)", "");
  if (map.num_trajectories < 0) f.error("num_trajectories is negative", std::to_string(map.num_trajectories));
  if (map.builder_options.size() > static_cast<size_t>(std::max(0, map.num_trajectories)))
    f.error("more trajectory builder options than trajectories",
            std::to_string(map.builder_options.size()) + " for " + std::to_string(map.num_trajectories));

  auto trajectoryOk = [&](int trajectory_id) { return trajectory_id >= 0 && trajectory_id < map.num_trajectories; };

  std::set<std::pair<int, int>> submap_ids, node_ids, finished_submap_ids;
  for (const Submap& s : map.submaps) {
    if (!submap_ids.insert({s.id.trajectory_id, s.id.submap_index}).second) f.error("duplicate submap id", str(s.id));
    if (!trajectoryOk(s.id.trajectory_id))
      f.error("submap trajectory id outside 0..num_trajectories-1", str(s.id));
    checkPose(s.local_pose, "submap local pose", str(s.id), options, &f);
    checkPose(s.global_pose, "submap global pose", str(s.id), options, &f);
    checkGrid(s, &f);
    if (!s.finished) f.warning("unfinished submap (a frozen map never matches against it)", str(s.id));
  }

  std::map<int, int64_t> last_timestamp;
  for (const TrajectoryNode& n : map.nodes) {
    if (!node_ids.insert({n.id.trajectory_id, n.id.node_index}).second) f.error("duplicate node id", str(n.id));
    if (!trajectoryOk(n.id.trajectory_id)) f.error("node trajectory id outside 0..num_trajectories-1", str(n.id));
    checkPose(n.local_pose, "node local pose", str(n.id), options, &f);
    checkPose(n.global_pose, "node global pose", str(n.id), options, &f);
    Rigid3 gravity;
    gravity.rotation = n.gravity_alignment;
    checkPose(gravity, "node gravity alignment", str(n.id), options, &f);
    size_t bad_points = 0;
    for (const Eigen::Vector3f& p : n.points) bad_points += !p.allFinite();
    if (bad_points) f.error("node points are not finite", str(n.id) + ": " + std::to_string(bad_points) + " points");
    const auto last = last_timestamp.find(n.id.trajectory_id);
    if (last != last_timestamp.end() && n.timestamp < last->second)
      f.warning("node timestamps decrease within a trajectory", str(n.id));
    last_timestamp[n.id.trajectory_id] = n.timestamp;
  }

  std::set<std::pair<int, int>> nodes_in_submaps;
  for (const Constraint& c : map.constraints) {
    const std::string subject = str(c.submap_id) + " -> " + str(c.node_id);
    if (!submap_ids.count({c.submap_id.trajectory_id, c.submap_id.submap_index}))
      f.error("constraint refers to a missing submap", subject);
    if (!node_ids.count({c.node_id.trajectory_id, c.node_id.node_index}))
      f.error("constraint refers to a missing node", subject);
    checkPose(c.relative_pose, "constraint relative pose", subject, options, &f);
    if (!std::isfinite(c.translation_weight) || !std::isfinite(c.rotation_weight) || c.translation_weight < 0 ||
        c.rotation_weight < 0)
      f.error("constraint weights are not finite and >= 0", subject);
    if (c.tag == Constraint::Tag::kIntraSubmap) nodes_in_submaps.insert({c.node_id.trajectory_id, c.node_id.node_index});
  }
  // A frozen map takes node-to-submap membership from INTRA_SUBMAP constraints.
  for (const TrajectoryNode& n : map.nodes)
    if (!nodes_in_submaps.count({n.id.trajectory_id, n.id.node_index}))
      f.warning("node belongs to no submap (no INTRA_SUBMAP constraint)", str(n.id));

  if (info) {
    for (const SubmapId& id : info->submaps_without_pose) f.error("submap has no pose in the pose graph", str(id));
    for (const NodeId& id : info->nodes_without_pose) f.error("node has no pose in the pose graph", str(id));
    if (info->num_builder_options != info->num_pose_graph_trajectories)
      f.error("trajectory builder options and pose graph trajectories differ in number",
              std::to_string(info->num_builder_options) + " options entries, " +
                  std::to_string(info->num_pose_graph_trajectories) + " trajectories");
    // Cartographer writes a record for every pose graph entry; missing ones mean the file was cut at a
    // record boundary (the framing has no index or trailer to tell).
    if (info->num_submap_poses_without_data)
      f.error("pose graph lists submaps that have no Submap record (truncated file?)",
              std::to_string(info->num_submap_poses_without_data) + " submaps");
    if (info->num_node_poses_without_data)
      f.error("pose graph lists nodes that have no Node record (truncated file?)",
              std::to_string(info->num_node_poses_without_data) + " nodes");
    if (info->num_unknown_records)
      f.warning("records of an unknown type were skipped", std::to_string(info->num_unknown_records) + " records");
  }

  ValidationReport report;
  f.into(&report);
  return report;
}

}  // namespace ogm2pgbm
