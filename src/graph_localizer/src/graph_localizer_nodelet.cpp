// The graph localizer on ROS: scans and odometry in, map -> odom, pose, status and markers out.
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>
#include <std_msgs/Float32.h>
#include <std_msgs/String.h>
#include <std_srvs/Empty.h>
#include <tf2/utils.h>
#include <tf2_geometry_msgs/tf2_geometry_msgs.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <pluginlib/class_list_macros.hpp>

#include "bim_map_server/ros_conversions.h"
#include "bim_map_server/ros_parameter_source.h"
#include "bim_map_server/storey_set.h"
#include "graph_localizer/LocalizationStatus.h"
#include "graph_localizer/config_reader.h"
#include "graph_localizer/graph_localizer.h"
#include "graph_localizer/map_to_odom.h"
#include "graph_localizer/scan_preprocessor.h"
#include "graph_localizer/transform_smoother.h"
#include "graph_localizer/visualization.h"

namespace graph_localizer {

namespace {

Pose2 toPose2(const geometry_msgs::Transform& t) {
  return {t.translation.x, t.translation.y, tf2::getYaw(t.rotation)};
}
Pose2 toPose2(const geometry_msgs::Pose& p) { return {p.position.x, p.position.y, tf2::getYaw(p.orientation)}; }
// Throttling by wall time: ROS_*_THROTTLE runs on ROS time, which jumps back when a bag loops and would then
// silence a warning until the clock catches up again.
class WallThrottle {
 public:
  bool due(double period) {
    const ros::WallTime now = ros::WallTime::now();
    if (!last_.isZero() && (now - last_).toSec() < period) return false;
    last_ = now;
    return true;
  }

 private:
  ros::WallTime last_;
};

geometry_msgs::Quaternion yawQuaternion(double yaw) {
  geometry_msgs::Quaternion q;
  q.z = std::sin(yaw / 2.0);
  q.w = std::cos(yaw / 2.0);
  return q;
}

}  // namespace

class GraphLocalizerNodelet : public nodelet::Nodelet {
 public:
  void onInit() override {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    pnh.param<std::string>("map_frame", map_frame_, "map");
    pnh.param<std::string>("odom_frame", odom_frame_, "odom");
    pnh.param<std::string>("base_frame", base_frame_, "base_link");
    pnh.param("transform_tolerance", transform_tolerance_, 0.1);
    pnh.param("wait_for_handoff", wait_for_handoff_, false);
    pnh.param("initial_pose_search", initial_pose_search_, true);
    const bim_map_server::RosParameterSource params(pnh);
    config_ = readLocalizerConfig(params);
    preprocessor_ = ScanPreprocessor(config_.scan);
    smoother_ = TransformSmoother(readSmootherOptions(params));

    status_pub_ = nh.advertise<LocalizationStatus>("graph_localizer/status", 1, true);
    pose_pub_ = nh.advertise<geometry_msgs::PoseWithCovarianceStamped>("graph_pose", 100, true);
    markers_pub_ = nh.advertise<visualization_msgs::MarkerArray>("graph_localizer/markers", 1);
    frozen_pub_ = nh.advertise<visualization_msgs::MarkerArray>("graph_localizer/frozen_map", 1, true);
    map_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("graph_localizer/map", 1, true);
    path_pub_ = nh.advertise<nav_msgs::Path>("graph_localizer/path", 1);
    timing_pub_ = nh.advertise<std_msgs::Float32>("graph_localizer/processing_time", 100);

    std::string pbstream, storeys;
    pnh.param<std::string>("pbstream", pbstream, "");
    pnh.param<std::string>("storeys", storeys, "");
    if (pbstream.empty() && storeys.empty()) {
      publishStatus(ros::Time::now(), "no map: set ~pbstream to a .pbstream file (or ~storeys to a storey index)");
      NODELET_ERROR("graph_localizer: ~pbstream is not set; nothing to localize against");
      return;
    }
    if (!pbstream.empty() && !storeys.empty()) {
      publishStatus(ros::Time::now(), "no map: set only one of ~pbstream and ~storeys");
      NODELET_ERROR("graph_localizer: both ~pbstream (%s) and ~storeys (%s) are set; set exactly one",
                    pbstream.c_str(), storeys.c_str());
      return;
    }
    if (!storeys.empty()) {
      // The storey set: the map follows the map server's `storey` topic (subscribed below, once tf is up).
      try {
        storeys_ = bim_map_server::loadStoreySet(storeys);
      } catch (const std::exception& e) {
        publishStatus(ros::Time::now(), std::string("no map: ") + e.what());
        NODELET_ERROR("graph_localizer: %s; the nodelet stays up without a map", e.what());
        return;
      }
      NODELET_INFO("graph_localizer: storey set %s (%s); waiting for the map server's storey topic",
                   storeys.c_str(), storeys_.listing().c_str());
      publishStatus(ros::Time::now(), "waiting for the storey topic");
    } else {
      try {
        installMap(FrozenMap::load(pbstream, config_.grid), pbstream);
      } catch (const std::exception& e) {
        publishStatus(ros::Time::now(), std::string("no map: ") + e.what());
        NODELET_ERROR("graph_localizer: %s; the nodelet stays up without a map", e.what());
        return;
      }
      startPose();
      // Latched from the start, not only from the first usable scan on: GMCL, dormant while we track, wakes on
      // our IDLE, also when this nodelet is restarted in a running system (and its scans cannot be used yet).
      publishStatus(ros::Time::now(), wait_for_handoff_ ? "started: waiting for a hand-off" : "started");
    }

    tf_buffer_ = std::make_unique<tf2_ros::Buffer>(ros::Duration(30.0));
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, nh);
    // Scans are processed strictly in stamp order from one queue: a scan waits there until odometry covers its
    // stamp (at most ~scan_tf_timeout of newer scans), so the same bag always gives the same input sequence.
    // (tf2_ros::MessageFilter may release a waiting scan after a newer one that was transformable on arrival.)
    pnh.param("scan_tf_timeout", scan_tf_timeout_, 0.5);
    scan_sub_ = nh.subscribe("scan", 200, &GraphLocalizerNodelet::onScanMessage, this);
    drain_timer_ = nh.createWallTimer(ros::WallDuration(0.005), [this](const ros::WallTimerEvent&) {
      std::lock_guard<std::mutex> lock(mutex_);
      drainScans();
    });
    initial_pose_sub_ = nh.subscribe("initialpose", 2, &GraphLocalizerNodelet::onInitialPose, this);
    handoff_sub_ = nh.subscribe("handoff/pose", 2, &GraphLocalizerNodelet::onHandoff, this);
    gmcl_status_sub_ = nh.subscribe("gmcl/status", 2, &GraphLocalizerNodelet::onGmclStatus, this);
    global_srv_ = nh.advertiseService("graph_localizer/global_localization", &GraphLocalizerNodelet::onGlobal, this);
    if (!storeys_.storeys.empty()) storey_sub_ = nh.subscribe("storey", 2, &GraphLocalizerNodelet::onStorey, this);
  }

 private:
  // Makes `map` the one localized against (a fresh localizer) and publishes its renderings.
  void installMap(std::shared_ptr<FrozenMap> map, const std::string& path) {
    map_ = std::move(map);
    localizer_ = std::make_unique<GraphLocalizer>(map_, config_);
    NODELET_INFO("graph_localizer: loaded %s: %zu finished submaps (%zu unfinished skipped), %zu nodes",
                 path.c_str(), map_->submaps().size(), map_->numSkippedUnfinished(), map_->nodePoses().size());
    const ros::Time now = ros::Time::now();
    map_pub_.publish(bim_map_server::toOccupancyGridMsg(map_->rendered(), map_frame_, now));
    frozen_pub_.publish(frozenMapMarkers(*map_, map_frame_, now));
  }

  // The pose-graph map of a storey: `<map stem>.pbstream` beside the storey's map yaml (scripts/build_maps.sh).
  static std::string storeyPbstream(const bim_map_server::StoreyInfo& storey) {
    const std::string& yaml = storey.map_yaml;
    const size_t dot = yaml.find_last_of('.');
    const size_t slash = yaml.find_last_of('/');
    const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash);
    return (has_ext ? yaml.substr(0, dot) : yaml) + ".pbstream";
  }

  // The map server serves another storey (switch_storey, e.g. after an elevator ride): load that storey's
  // pose-graph map and start over on it. Tracking state of the old storey is void; the robot is found again
  // by GMCL's global localization on the new /map (which wakes on our IDLE) and its hand-off, or by our own
  // global localization when not waiting for a hand-off.
  void onStorey(const std_msgs::String::ConstPtr& msg) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (msg->data == storey_) return;  // the same storey again (a latched repeat)
    }
    const int index = storeys_.find(msg->data);
    std::shared_ptr<FrozenMap> map;
    std::string path, problem;
    if (index < 0) {
      problem = "storey '" + msg->data + "' is not in " + storeys_.index_path + " (available: " + storeys_.listing() + ")";
    } else {
      path = storeyPbstream(storeys_.storeys[index]);
      try {
        map = FrozenMap::load(path, config_.grid);  // outside the lock: scans keep queueing meanwhile
      } catch (const std::exception& e) {
        problem = std::string(e.what()) + " (the pose-graph map of storey '" + msg->data +
                  "'; make it with: rosrun ogm2pgbm ogm2pgbm " + storeys_.storeys[index].map_yaml + " -o " + path + ")";
      }
    }
    std::lock_guard<std::mutex> lock(mutex_);
    const bool first = storey_.empty();
    storey_ = msg->data;
    smoother_.clear();
    path_.poses.clear();
    publishing_tf_ = false;
    handoff_pending_ = false;
    jump_on_next_fix_ = false;
    last_tf_stamp_ = ros::Time();
    if (!map) {
      map_.reset();
      localizer_.reset();
      NODELET_ERROR("graph_localizer: %s; no map until another storey is served", problem.c_str());
      publishStatus(ros::Time::now(), "no map: " + problem);
      return;
    }
    installMap(map, path);
    if (!first) use_initial_pose_ = false;  // the initial pose was on the first storey
    startPose();
    NODELET_INFO("graph_localizer: storey '%s'", storey_.c_str());
    publishStatus(ros::Time::now(), "storey " + storey_ + ": " + (wait_for_handoff_ && !first ? "waiting for a hand-off" : "started"),
                  "storey");
  }

  // The pose to start from: the initial_pose_* parameters, else global localization (unless waiting for
  // GMCL's hand-off).
  void startPose() {
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    double x, y, a;
    if (use_initial_pose_ && pnh.getParam("initial_pose_x", x) && pnh.getParam("initial_pose_y", y)) {
      pnh.param("initial_pose_a", a, 0.0);
      localizer_->setPose(Pose2(x, y, a), initial_pose_search_);
      NODELET_INFO("graph_localizer: starting at initial pose (%.2f, %.2f, %.2f)", x, y, a);
    } else if (!wait_for_handoff_) {
      localizer_->startGlobalLocalization();
      NODELET_INFO("graph_localizer: no initial pose: global localization");
    } else {
      NODELET_INFO("graph_localizer: waiting for a hand-off (handoff/pose) or /initialpose");
    }
  }

  void onScanMessage(const sensor_msgs::LaserScan::ConstPtr& scan) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!localizer_) return;  // a storey set before its first storey, or a storey without a pose-graph map
    const ros::Time stamp = scan->header.stamp;
    if (!last_received_stamp_.isZero() && stamp + ros::Duration(0.5) < last_received_stamp_) {
      // Time went backwards (a bag looping): forget everything, as AMCL does.
      NODELET_WARN("graph_localizer: time jumped back from %.3f to %.3f; resetting", last_received_stamp_.toSec(),
                   stamp.toSec());
      pending_scans_.clear();
      tf_buffer_->clear();
      localizer_->reset();
      smoother_.clear();
      path_.poses.clear();
      publishing_tf_ = false;
      startPose();
      last_stamp_ = ros::Time();
      pending_event_ = "reset";  // told with the next status (the protocol's timing stays as it was)
    }
    last_received_stamp_ = stamp;
    // In stamp order (a scan arriving out of order on the wire is put in its place).
    auto it = pending_scans_.end();
    while (it != pending_scans_.begin() && (*(it - 1))->header.stamp > stamp) --it;
    pending_scans_.insert(it, scan);
    drainScans();
  }

  // Processes the waiting scans, oldest first, as far as odometry covers them; drops (with a warning) a scan that
  // still has no transform when scans scan_tf_timeout newer have arrived.
  void drainScans() {
    while (localizer_ && !pending_scans_.empty()) {
      const sensor_msgs::LaserScan::ConstPtr scan = pending_scans_.front();
      std::string error;
      const bool ready = tf_buffer_->canTransform(odom_frame_, base_frame_, scan->header.stamp, &error) &&
                         tf_buffer_->canTransform(base_frame_, scan->header.frame_id, scan->header.stamp, &error) &&
                         (!deskewed(*scan) || tf_buffer_->canTransform(odom_frame_, base_frame_, sweepEnd(*scan), &error));
      if (!ready) {
        const double waited = (pending_scans_.back()->header.stamp - scan->header.stamp).toSec();
        if (waited < scan_tf_timeout_ && pending_scans_.size() < 200) return;
        if (drop_throttle_.due(5.0))
          NODELET_WARN("graph_localizer: dropped a scan (frame '%s', t=%.3f): no transform %s -> %s -> %s for it "
                       "after %.2f s of newer scans (%s)",
                       scan->header.frame_id.c_str(), scan->header.stamp.toSec(), odom_frame_.c_str(),
                       base_frame_.c_str(), scan->header.frame_id.c_str(), waited, error.c_str());
        pending_scans_.pop_front();
        continue;
      }
      pending_scans_.pop_front();
      processScan(scan);
    }
  }

  // A sweeping laser's scan (time_increment > 0) is deskewed by the odometry over its sweep.
  bool deskewed(const sensor_msgs::LaserScan& scan) const {
    return preprocessor_.deskews() && scan.time_increment > 0.0f && scan.ranges.size() > 1 &&
           std::isfinite(scan.time_increment) && scan.time_increment * scan.ranges.size() < 1.0f;
  }
  static ros::Time sweepEnd(const sensor_msgs::LaserScan& scan) {
    return scan.header.stamp + ros::Duration(static_cast<double>(scan.time_increment) * (scan.ranges.size() - 1));
  }

  void processScan(const sensor_msgs::LaserScan::ConstPtr& scan) {
    const auto t0 = std::chrono::steady_clock::now();
    const ros::Time stamp = scan->header.stamp;
    last_stamp_ = stamp;
    Pose2 laser_in_base, odom;
    std::optional<SweepMotion> sweep;
    try {
      laser_in_base = toPose2(tf_buffer_->lookupTransform(base_frame_, scan->header.frame_id, stamp).transform);
      odom = odomPose(stamp);
      if (deskewed(*scan)) sweep = SweepMotion{odom.between(odomPose(sweepEnd(*scan)))};
    } catch (const tf2::TransformException& e) {
      if (tf_throttle_.due(5.0)) NODELET_WARN("graph_localizer: skipping scan at t=%.3f: %s", stamp.toSec(), e.what());
      return;
    }
    ScanStats stats;
    const auto points = preprocessor_.process(scan->ranges, scan->angle_min, scan->angle_increment, scan->range_min,
                                              scan->range_max, laser_in_base, &stats, sweep ? &*sweep : nullptr);
    if (!stats.bad_geometry.empty()) {
      if (geometry_throttle_.due(5.0))
        NODELET_WARN("graph_localizer: scan at t=%.3f from '%s' skipped: %s", stamp.toSec(), scan->header.frame_id.c_str(),
                     stats.bad_geometry.c_str());
      return;
    }
    if (points.empty()) {
      if (scan_throttle_.due(5.0))
        NODELET_WARN("graph_localizer: scan at t=%.3f has no valid return (%zu beams, %zu NaN/inf, %zu out of range)",
                     stamp.toSec(), stats.beams, stats.invalid, stats.out_of_range);
      return;
    }
    const LocalizerState before = localizer_->state();
    const LocalizerUpdate u = localizer_->addScan(stamp.toSec(), points, odom);
    if (!u.event.empty() && u.event != "empty scan")
      NODELET_INFO("graph_localizer: %s at t=%.3f (score %.2f, pose %.2f %.2f %.2f)", u.event.c_str(), stamp.toSec(),
                   u.score, u.pose.x, u.pose.y, u.pose.yaw);
    if (u.state == LocalizerState::kTracking && u.has_pose) {
      publishPose(stamp, u);
      publishTransform(stamp, u.pose, odom, before != LocalizerState::kTracking);
    } else if (publishing_tf_) {
      publishing_tf_ = false;  // lost: leave map -> odom to GMCL
      smoother_.clear();
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std_msgs::Float32 timing;
    timing.data = static_cast<float>(ms);
    if (u.new_node || u.state != LocalizerState::kTracking) timing_pub_.publish(timing);
    const std::string event = u.event == "empty scan" ? std::string() : u.event;
    if (u.state != last_published_state_ || publishing_tf_ != last_published_tf_ || !event.empty() ||
        (stamp - last_status_stamp_).toSec() > 0.5) {
      // The rule that made it lost stays in the message while lost (u.detail is kept until the next event that
      // explains itself); a relocalization says which search found it, how well it scores and how far it moved.
      const bool explained = !u.detail.empty() && (u.state == LocalizerState::kLost || event == "relocalized");
      publishStatus(stamp, explained ? (event.empty() ? "lost" : event) + ": " + u.detail : event, event);
    }
    if ((stamp - last_markers_stamp_).toSec() > 0.5) {
      markers_pub_.publish(windowMarkers(*localizer_, map_frame_, stamp, statusText(u)));
      path_pub_.publish(path_);
      last_markers_stamp_ = stamp;
    }
  }

  void publishPose(const ros::Time& stamp, const LocalizerUpdate& u) {
    geometry_msgs::PoseWithCovarianceStamped p;
    p.header.stamp = stamp;
    p.header.frame_id = map_frame_;
    p.pose.pose.position.x = u.pose.x;
    p.pose.pose.position.y = u.pose.y;
    p.pose.pose.orientation = yawQuaternion(u.pose.yaw);
    // AMCL's layout: x, y in [0], [1], [6], [7]; yaw in [35].
    const int idx[3] = {0, 1, 5};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) p.pose.covariance[idx[r] * 6 + idx[c]] = u.covariance(r, c);
    pose_pub_.publish(p);
    if (u.new_node) {
      geometry_msgs::PoseStamped ps;
      ps.header = p.header;
      ps.pose = p.pose.pose;
      path_.header = p.header;
      path_.poses.push_back(ps);
      if (path_.poses.size() > 5000) path_.poses.erase(path_.poses.begin(), path_.poses.begin() + 1000);
    }
  }

  // map -> odom, only while GMCL does not publish it; starts from GMCL's last transform after a hand-off.
  void publishTransform(const ros::Time& stamp, const Pose2& robot, const Pose2& odom, bool just_localized) {
    if (gmcl_publishing_tf_) {
      publishing_tf_ = false;
      return;
    }
    if (!publishing_tf_) {
      smoother_.clear();
      if (handoff_pending_) {
        // Continue from what GMCL published, so the switch does not jump.
        try {
          smoother_.reset(toPose2(tf_buffer_->lookupTransform(map_frame_, odom_frame_, ros::Time(0)).transform));
        } catch (const tf2::TransformException&) {
        }
      }
      handoff_pending_ = false;
      publishing_tf_ = true;
      publishing_tf_since_ = stamp;
    } else if (just_localized && jump_on_next_fix_) {
      smoother_.clear();  // an /initialpose from the user: jump there
    }
    jump_on_next_fix_ = false;
    const double dt = last_tf_stamp_.isZero() ? 0.025 : std::max(0.0, (stamp - last_tf_stamp_).toSec());
    last_tf_stamp_ = stamp;
    const Pose2 m = smoother_.step(robot, odom, dt);
    geometry_msgs::TransformStamped t;
    t.header.stamp = stamp + ros::Duration(transform_tolerance_);
    t.header.frame_id = map_frame_;
    t.child_frame_id = odom_frame_;
    t.transform.translation.x = m.x;
    t.transform.translation.y = m.y;
    t.transform.rotation = yawQuaternion(m.yaw);
    sendMapToOdomIfNewer(tf_broadcaster_, *tf_buffer_, t);
  }

  // The status text in rviz; with GMCL running, also its state and which of the two publishes map -> odom.
  std::string statusText(const LocalizerUpdate& u) const {
    char buf[320];
    int n = std::snprintf(buf, sizeof(buf), "graph_localizer: %s%s, score %.2f", toString(u.state),
                          publishing_tf_ ? " (publishing map->odom)" : "", u.score);
    if (gmcl_seen_ && n > 0 && n < static_cast<int>(sizeof(buf))) {
      static const char* const kStates[] = {"idle", "initializing", "tracking", "lost", "dormant"};
      const char* gmcl = gmcl_state_ < 5 ? kStates[gmcl_state_] : "?";
      const char* active = publishing_tf_ ? "graph_localizer" : gmcl_publishing_tf_ ? "gmcl" : "none";
      std::snprintf(buf + n, sizeof(buf) - n, "\ngmcl: %s, match %.2f\nmap->odom: %s%s%s", gmcl, gmcl_match_score_,
                    active, storey_.empty() ? "" : ", storey ", storey_.c_str());
    }
    return buf;
  }

  void publishStatus(const ros::Time& stamp, const std::string& message, const std::string& event = "") {
    LocalizationStatus s;
    s.header.stamp = stamp;
    s.header.frame_id = map_frame_;
    s.localizer = "graph_localizer";
    s.message = message;
    s.event = event.empty() ? pending_event_ : event;
    if (s.event == pending_event_) pending_event_.clear();
    s.publishing_tf = publishing_tf_;
    if (publishing_tf_) s.publishing_tf_since = publishing_tf_since_;
    last_published_tf_ = publishing_tf_;
    if (localizer_) {
      const LocalizerUpdate& u = localizer_->last();
      switch (localizer_->state()) {
        case LocalizerState::kIdle: s.state = LocalizationStatus::IDLE; break;
        case LocalizerState::kInitializing: s.state = LocalizationStatus::INITIALIZING; break;
        case LocalizerState::kTracking: s.state = LocalizationStatus::TRACKING; break;
        case LocalizerState::kLost: s.state = LocalizationStatus::LOST; break;
      }
      s.match_score = static_cast<float>(u.score);
      s.pose.pose.position.x = u.pose.x;
      s.pose.pose.position.y = u.pose.y;
      s.pose.pose.orientation = yawQuaternion(u.pose.yaw);
      // Covariance and line agreement only of a pose (tracking or lost); none while idle or initializing.
      s.line_agreement = std::numeric_limits<float>::quiet_NaN();
      if (u.has_pose) {
        const int idx[3] = {0, 1, 5};  // AMCL's layout, as graph_pose
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) s.pose.covariance[idx[r] * 6 + idx[c]] = u.covariance(r, c);
        s.line_agreement = static_cast<float>(u.line_agreement);
      }
      last_published_state_ = localizer_->state();
    } else {
      s.state = LocalizationStatus::IDLE;
    }
    last_status_stamp_ = stamp;
    status_pub_.publish(s);
  }

  bool poseInMapFrame(const geometry_msgs::PoseWithCovarianceStamped& msg, const char* what) {
    if (msg.header.frame_id != map_frame_ && !(msg.header.frame_id.empty() && map_frame_ == "map")) {
      NODELET_WARN("graph_localizer: ignoring %s in frame '%s' (expected '%s')", what, msg.header.frame_id.c_str(),
                   map_frame_.c_str());
      return false;
    }
    const auto& p = msg.pose.pose;
    if (!std::isfinite(p.position.x) || !std::isfinite(p.position.y) || !std::isfinite(tf2::getYaw(p.orientation))) {
      NODELET_WARN("graph_localizer: ignoring %s with a non-finite pose", what);
      return false;
    }
    return true;
  }

  // The odometry pose (tf odom -> base) at `stamp`; throws tf2::TransformException where the buffer has none.
  Pose2 odomPose(const ros::Time& stamp) const {
    return toPose2(tf_buffer_->lookupTransform(odom_frame_, base_frame_, stamp).transform);
  }

  // The odometry pose at a given pose's stamp, so that the localizer carries the pose from then to its next
  // scan; none for a zero stamp or where the tf buffer has no odometry (then the pose holds at the next scan).
  std::optional<Pose2> odomAt(const ros::Time& stamp) const {
    if (stamp.isZero()) return std::nullopt;
    try {
      return odomPose(stamp);
    } catch (const tf2::TransformException&) {
      return std::nullopt;
    }
  }

  void onInitialPose(const geometry_msgs::PoseWithCovarianceStamped::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!localizer_ || !poseInMapFrame(*msg, "/initialpose")) return;
    localizer_->setPose(toPose2(msg->pose.pose), initial_pose_search_, true, odomAt(msg->header.stamp));
    jump_on_next_fix_ = true;
    NODELET_INFO("graph_localizer: /initialpose (%.2f, %.2f, %.2f): relocalizing", msg->pose.pose.position.x,
                 msg->pose.pose.position.y, tf2::getYaw(msg->pose.pose.orientation));
    publishStatus(msg->header.stamp.isZero() ? ros::Time::now() : msg->header.stamp, "relocalizing at /initialpose",
                  "initial pose");
  }

  void onHandoff(const geometry_msgs::PoseWithCovarianceStamped::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!localizer_ || !poseInMapFrame(*msg, "hand-off pose")) return;
    if (localizer_->state() == LocalizerState::kTracking) {
      // Tracking already (it recovered by itself while GMCL relocalized): keep its own pose; TRACKING confirms
      // the hand-off and GMCL goes dormant. The switch continues from GMCL's map -> odom only when the two agree.
      const Pose2 own = localizer_->last().pose, given = toPose2(msg->pose.pose);
      const Pose2 d = own.between(given);
      handoff_pending_ = std::hypot(d.x, d.y) < 0.3 && std::abs(d.yaw) < 0.17;
      NODELET_INFO("graph_localizer: hand-off from GMCL at (%.2f, %.2f, %.2f) while tracking at (%.2f, %.2f, %.2f): "
                   "kept the tracked pose", given.x, given.y, given.yaw, own.x, own.y, own.yaw);
      publishStatus(msg->header.stamp, "tracking: kept its own pose (hand-off " +
                                           std::to_string(std::hypot(d.x, d.y)).substr(0, 4) + " m away)",
                    "hand-off ignored");
      return;
    }
    localizer_->setPose(toPose2(msg->pose.pose), true, /*trusted=*/false, odomAt(msg->header.stamp));
    handoff_pending_ = true;
    NODELET_INFO("graph_localizer: hand-off from GMCL at (%.2f, %.2f, %.2f)", msg->pose.pose.position.x,
                 msg->pose.pose.position.y, tf2::getYaw(msg->pose.pose.orientation));
    publishStatus(msg->header.stamp, "aligning the hand-off pose", "hand-off received");
  }

  void onGmclStatus(const LocalizationStatus::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    gmcl_publishing_tf_ = msg->publishing_tf;
    gmcl_seen_ = true;
    gmcl_state_ = msg->state;
    gmcl_match_score_ = msg->match_score;
  }

  bool onGlobal(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (localizer_) localizer_->startGlobalLocalization();
    return localizer_ != nullptr;
  }

  std::string map_frame_, odom_frame_, base_frame_;
  LocalizerConfig config_;
  bim_map_server::StoreySet storeys_;  // empty unless ~storeys is set
  std::string storey_;                 // id or name of the storey localized on (storey set only)
  bool use_initial_pose_ = true;
  bool gmcl_seen_ = false;  // GMCL's last gmcl/status, for the status text
  uint8_t gmcl_state_ = 0;
  float gmcl_match_score_ = 0.0f;
  double transform_tolerance_ = 0.1;
  bool wait_for_handoff_ = false, initial_pose_search_ = true;
  std::shared_ptr<FrozenMap> map_;
  std::unique_ptr<GraphLocalizer> localizer_;
  ScanPreprocessor preprocessor_;
  TransformSmoother smoother_;
  std::mutex mutex_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  ros::Subscriber scan_sub_;
  ros::WallTimer drain_timer_;
  std::deque<sensor_msgs::LaserScan::ConstPtr> pending_scans_;
  ros::Time last_received_stamp_;
  double scan_tf_timeout_ = 0.5;
  ros::Subscriber initial_pose_sub_, handoff_sub_, gmcl_status_sub_, storey_sub_;
  ros::Publisher status_pub_, pose_pub_, markers_pub_, frozen_pub_, map_pub_, path_pub_, timing_pub_;
  ros::ServiceServer global_srv_;
  ros::Time last_stamp_, last_tf_stamp_, last_status_stamp_, last_markers_stamp_;
  ros::Time publishing_tf_since_;  // when publishing_tf_ last became true
  std::string pending_event_;      // an event for the next status (the reset after time went back)
  LocalizerState last_published_state_ = LocalizerState::kIdle;
  nav_msgs::Path path_;
  bool last_published_tf_ = false;
  WallThrottle drop_throttle_, tf_throttle_, scan_throttle_, geometry_throttle_;
  bool publishing_tf_ = false, gmcl_publishing_tf_ = false, handoff_pending_ = false, jump_on_next_fix_ = false;
};

}  // namespace graph_localizer

PLUGINLIB_EXPORT_CLASS(graph_localizer::GraphLocalizerNodelet, nodelet::Nodelet)
