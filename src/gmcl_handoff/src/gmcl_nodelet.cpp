// The ROS front end of GmclFilter and HandoffMonitor: reads parameters, converts messages, publishes
// gmcl_pose, particlecloud, ser_cells, map -> odom, handoff/pose and gmcl/status.
#include <boost/make_shared.hpp>
#include <geometry_msgs/PoseArray.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <mrpt/ros1bridge/pose.h>
#include <nav_msgs/GetMap.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/SetMap.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>
#include <std_srvs/Empty.h>
#include <tf2/utils.h>
#include <tf2_geometry_msgs/tf2_geometry_msgs.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/Marker.h>

#include <cctype>
#include <limits>
#include <map>
#include <memory>
#include <pluginlib/class_list_macros.hpp>
#include <set>

#include "bim_map_server/ros_conversions.h"
#include "gmcl_handoff/gmcl_filter.h"
#include "gmcl_handoff/handoff_monitor.h"
#include "gmcl_handoff/ros_parameters.h"
#include "graph_localizer/LocalizationStatus.h"
#include "graph_localizer/map_to_odom.h"

namespace gmcl_handoff {

using graph_localizer::LocalizationStatus;
using mrpt::math::TPose2D;
static_assert(LocalizationStatus::DORMANT == static_cast<uint8_t>(LocalizerState::kDormant) &&
                  LocalizationStatus::TRACKING == static_cast<uint8_t>(LocalizerState::kTracking),
              "LocalizerState must mirror graph_localizer/LocalizationStatus");

namespace {

TPose2D toPose2D(const tf2::Transform& t) { return {t.getOrigin().x(), t.getOrigin().y(), tf2::getYaw(t.getRotation())}; }

std::string stripSlash(const std::string& frame) { return !frame.empty() && frame[0] == '/' ? frame.substr(1) : frame; }

}  // namespace

// GMCL as a nodelet: ROS in and out around GmclFilter and HandoffMonitor.
class GmclNodelet : public nodelet::Nodelet {
 public:
  void onInit() override {
    try {
      init();
    } catch (const std::exception& e) {
      NODELET_ERROR("gmcl: cannot start: %s", e.what());  // never take the manager down
    }
  }

 private:
  void init() {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    ros_ = readRosParameters(pnh, &config_);
    filter_ = std::make_unique<GmclFilter>(config_);
    monitor_ = std::make_unique<HandoffMonitor>(config_.handoff);

    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_);
    pose_pub_ = nh.advertise<geometry_msgs::PoseWithCovarianceStamped>("gmcl_pose", 2, true);
    cloud_pub_ = nh.advertise<geometry_msgs::PoseArray>("particlecloud", 2, true);
    ser_pub_ = nh.advertise<visualization_msgs::Marker>("ser_cells", 1, true);
    handoff_pub_ = nh.advertise<geometry_msgs::PoseWithCovarianceStamped>("handoff/pose", 2, false);
    status_pub_ = nh.advertise<LocalizationStatus>("gmcl/status", 2, true);
    initial_pose_sub_ = nh.subscribe("initialpose", 2, &GmclNodelet::onInitialPose, this);
    peer_sub_ = nh.subscribe("graph_localizer/status", 10, &GmclNodelet::onPeerStatus, this);
    // While dormant, a graph localizer that went away (its nodelet unloaded, its process died) says nothing:
    // check that its status still has a publisher.
    peer_watch_ = nh.createWallTimer(ros::WallDuration(0.5), &GmclNodelet::watchPeer, this);
    global_srv_ = nh.advertiseService("global_localization", &GmclNodelet::onGlobalLocalization, this);
    nomotion_srv_ = nh.advertiseService("request_nomotion_update", &GmclNodelet::onNomotionUpdate, this);
    set_map_srv_ = nh.advertiseService("set_map", &GmclNodelet::onSetMap, this);
    if (ros_.use_map_topic)
      map_sub_ = nh.subscribe("map", 1, &GmclNodelet::onMap, this);
    else
      map_timer_ = nh.createTimer(ros::Duration(1.0), &GmclNodelet::requestStaticMap, this);
    setScansEnabled(true);
    publishStatus(true);
    NODELET_INFO("gmcl: waiting for a map (%s); %s at start; SER %s, optimal %s, intelligent %s, hand-off %s",
                 ros_.use_map_topic ? "topic map" : "service static_map",
                 ros_.start_global ? "global localization" : "initial pose", config_.use_ser ? "on" : "off",
                 config_.use_optimal ? "on" : "off", config_.use_intelligent ? "on" : "off",
                 config_.handoff.enabled ? "on" : "off");
  }

  void setScansEnabled(bool on) {
    // A deep queue: a global spread takes about a second; the scans behind it are cheap (most trigger no
    // update) and catch up, and no scan is lost to the timing of the spread.
    if (on && !scan_sub_) scan_sub_ = getNodeHandle().subscribe("scan", 50, &GmclNodelet::onScan, this);
    if (!on) scan_sub_.shutdown();  // dormant: no scan reaches this nodelet at all
    last_scan_stamp_ = -1.0;        // scans seen before a dormant spell say nothing about the clock now
  }

  // --- Map ---
  void onMap(const nav_msgs::OccupancyGridConstPtr& msg) {
    if (ros_.first_map_only && filter_->hasMap()) return;
    applyMap(*msg, "topic map");
  }

  void requestStaticMap(const ros::TimerEvent&) {
    nav_msgs::GetMap srv;
    if (!ros::service::call("static_map", srv)) {
      NODELET_WARN_THROTTLE(10.0, "gmcl: service static_map not available yet");
      return;
    }
    if (applyMap(srv.response.map, "service static_map")) map_timer_.stop();
  }

  bool applyMap(const nav_msgs::OccupancyGrid& msg, const char* source) {
    if (msg.data.size() != static_cast<size_t>(msg.info.width) * msg.info.height) {
      NODELET_ERROR("gmcl: map from %s rejected: %zu cells for %u x %u", source, msg.data.size(), msg.info.width,
                    msg.info.height);
      return false;
    }
    if (stripSlash(msg.header.frame_id) != ros_.global_frame_id)
      NODELET_WARN("gmcl: map from %s is in frame '%s', used as '%s'", source, msg.header.frame_id.c_str(),
                   ros_.global_frame_id.c_str());
    const bool first = !filter_->hasMap();
    try {
      filter_->setMap(bim_map_server::fromOccupancyGridMsg(msg));
    } catch (const std::invalid_argument& e) {
      NODELET_ERROR("gmcl: map from %s rejected: %s", source, e.what());
      return false;
    }
    NODELET_INFO("gmcl: map from %s: %u x %u cells at %.3f m", source, msg.info.width, msg.info.height,
                 msg.info.resolution);
    if (!monitor_->processesScans()) return true;  // dormant: the wake-up relocalizes on the new map
    if (first && !ros_.start_global)
      filter_->initializeAround({config_.initial_pose_x, config_.initial_pose_y, config_.initial_pose_a},
                                initialCovariance(config_.initial_cov_xx, config_.initial_cov_yy, config_.initial_cov_aa));
    else
      filter_->requestGlobalLocalization();  // the start, or a new map (another storey): the old particles are void
    monitor_->onFilterReset();
    event_ = "new map";
    publishStatus(true);
    return true;
  }

  static mrpt::math::CMatrixDouble33 initialCovariance(double xx, double yy, double aa) {
    mrpt::math::CMatrixDouble33 c;
    c.setZero();
    c(0, 0) = std::max(xx, 1e-6), c(1, 1) = std::max(yy, 1e-6), c(2, 2) = std::max(aa, 1e-8);
    return c;
  }

  // --- Scans ---
  // The laser's mounting on base_link (static, looked up once per frame). False if not available yet.
  bool laserMount(const std::string& frame, TPose2D* mount, bool* upside_down) {
    auto it = mounts_.find(frame);
    if (it == mounts_.end()) {
      try {
        const auto t = tf_buffer_->lookupTransform(ros_.base_frame_id, frame, ros::Time(0));
        tf2::Transform tr;
        tf2::fromMsg(t.transform, tr);
        // A laser mounted upside down (z axis pointing down) scans clockwise in base_link; its heading is
        // where its x axis points, whatever the roll.
        const bool flipped = tr.getBasis().getColumn(2).z() < 0.0;
        const tf2::Vector3 x_axis = tr.getBasis().getColumn(0);
        const TPose2D mount(tr.getOrigin().x(), tr.getOrigin().y(), std::atan2(x_axis.y(), x_axis.x()));
        it = mounts_.emplace(frame, std::make_pair(mount, flipped)).first;
      } catch (const tf2::TransformException& e) {
        // Throttled per frame: a frame that is missing for good is named even right after another one was
        // reported (e.g. the real laser's static transform arriving late at start-up).
        if (throttle("no transform to frame '" + frame + "'"))
          NODELET_WARN("gmcl: scan skipped: no transform from '%s' to its frame '%s': %s", ros_.base_frame_id.c_str(),
                       frame.c_str(), e.what());
        return false;
      }
    }
    *mount = it->second.first;
    *upside_down = it->second.second;
    return true;
  }

  void onScan(const sensor_msgs::LaserScanConstPtr& msg) {
    if (!monitor_->processesScans()) return;
    RangeScan scan;
    bool flipped = false;
    if (!laserMount(msg->header.frame_id, &scan.laser_pose, &flipped)) return;
    TPose2D odom;
    try {
      // The odometry of the scan's time usually arrives with it; wait briefly if it is just behind.
      tf2::Transform t;
      tf2::fromMsg(tf_buffer_->lookupTransform(ros_.odom_frame_id, ros_.base_frame_id, msg->header.stamp,
                                               ros::Duration(0.05)).transform, t);
      odom = toPose2D(t);
    } catch (const tf2::TransformException& e) {
      NODELET_WARN_THROTTLE(5.0, "gmcl: scan skipped: no odometry %s -> %s at %.3f: %s", ros_.odom_frame_id.c_str(),
                            ros_.base_frame_id.c_str(), msg->header.stamp.toSec(), e.what());
      return;
    }
    scan.stamp = msg->header.stamp.toSec();
    if (last_scan_stamp_ > 0.0 && scan.stamp < last_scan_stamp_ - 1e-3) {
      // Time went backwards (a bag looped or restarted): the robot may be anywhere and the odometry restarted.
      // Reset as AMCL does on a clock jump: a global localization from the next scan (tf2 clears its buffer).
      NODELET_WARN("gmcl: time went backwards by %.3f s (bag looped or restarted?): restarting global localization",
                   last_scan_stamp_ - scan.stamp);
      filter_->requestGlobalLocalization();
      force_update_ = false;
    }
    last_scan_stamp_ = scan.stamp;
    scan.angle_min = flipped ? -msg->angle_min : msg->angle_min;
    scan.angle_increment = flipped ? -msg->angle_increment : msg->angle_increment;
    scan.range_min = msg->range_min;
    scan.range_max = msg->range_max;
    scan.ranges = msg->ranges;
    const UpdateReport rep = filter_->process(odom, scan, force_update_);
    if (!rep.skipped.empty() && throttle(rep.skipped))
      NODELET_WARN("gmcl: scan from '%s' at %.3f skipped: %s", msg->header.frame_id.c_str(), scan.stamp,
                   rep.skipped.c_str());
    last_skip_ = rep.skipped;
    if (rep.updated) {
      force_update_ = false;
      if (rep.spread) monitor_->onFilterReset();
      const GmclEstimate& e = filter_->estimate();
      // map -> odom = (map -> base_link) * (odom -> base_link)^-1, at the scan's time.
      map_to_odom_ = mrpt::ros1bridge::toROS_tfTransform(e.pose) * mrpt::ros1bridge::toROS_tfTransform(odom).inverse();
      have_map_to_odom_ = true;
      publishEstimate(msg->header.stamp, rep);
      if (rep.reseeded)
        NODELET_INFO("gmcl: the particles sat at a place the scans ruled out; redrawn at the one left (%.2f, %.2f, %.2f)",
                     e.pose.x, e.pose.y, e.pose.phi);
      if (monitor_->onEstimate(scan.stamp, e.cov, e.match_score, e.places)) {
        handoff_pub_.publish(poseMsg(msg->header.stamp));
        frozen_map_to_odom_ = map_to_odom_;  // until confirmed, GMCL's map -> odom is the handed-off one
        NODELET_INFO("gmcl: converged at (%.2f, %.2f, %.2f), one place left (%d told apart by the scans); pose handed "
                     "to the graph localizer", e.pose.x, e.pose.y, e.pose.phi, e.places.refuted);
        event_ = "hand-off sent";
      }
    }
    const int timeouts = monitor_->timeouts();
    monitor_->onTime(scan.stamp);
    if (monitor_->timeouts() > timeouts) event_ = "hand-off timed out";
    publishTf(msg->header.stamp);
    publishStatus(false);
  }

  // Throttled per kind of problem (the reason without its numbers): each distinct problem is reported at
  // once, a recurring one every 5 s.
  bool throttle(const std::string& reason) {
    std::string kind;
    for (char ch : reason) kind += std::isdigit(static_cast<unsigned char>(ch)) ? '#' : ch;
    const ros::WallTime now = ros::WallTime::now();
    auto it = last_warned_.find(kind);
    if (it != last_warned_.end() && (now - it->second).toSec() < 5.0) return false;
    last_warned_[kind] = now;
    return true;
  }

  void publishTf(const ros::Time& stamp) {
    if (!ros_.tf_broadcast || !have_map_to_odom_ || !monitor_->publishesTf()) return;
    geometry_msgs::TransformStamped t;
    t.header.stamp = stamp + ros::Duration(ros_.transform_tolerance);  // valid until the next scan, as AMCL's
    t.header.frame_id = ros_.global_frame_id;
    t.child_frame_id = ros_.odom_frame_id;
    t.transform = tf2::toMsg(monitor_->tfFrozen() ? frozen_map_to_odom_ : map_to_odom_);
    if (graph_localizer::sendMapToOdomIfNewer(tf_broadcaster_, *tf_buffer_, t)) published_tf_ = true;
  }

  geometry_msgs::PoseWithCovarianceStamped poseMsg(const ros::Time& stamp) const {
    const GmclEstimate& e = filter_->estimate();
    geometry_msgs::PoseWithCovarianceStamped p;
    p.header.stamp = stamp;
    p.header.frame_id = ros_.global_frame_id;
    p.pose.pose = mrpt::ros1bridge::toROS_Pose(e.pose);
    // AMCL's layout: the x-y block and yaw-yaw of the 6 x 6 (x, y, z, roll, pitch, yaw) covariance.
    p.pose.covariance[0] = e.cov(0, 0);
    p.pose.covariance[1] = p.pose.covariance[6] = e.cov(0, 1);
    p.pose.covariance[7] = e.cov(1, 1);
    p.pose.covariance[35] = e.cov(2, 2);
    return p;
  }

  void publishEstimate(const ros::Time& stamp, const UpdateReport& rep) {
    pose_pub_.publish(poseMsg(stamp));
    geometry_msgs::PoseArray cloud;
    cloud.header.stamp = stamp;
    cloud.header.frame_id = ros_.global_frame_id;
    for (const TPose2D& p : filter_->particlePoses()) cloud.poses.push_back(mrpt::ros1bridge::toROS_Pose(p));
    cloud_pub_.publish(cloud);
    if (rep.ser_size > 0 && filter_->energyMap() && (stamp - last_ser_publish_).toSec() > 1.0) {
      last_ser_publish_ = stamp;
      visualization_msgs::Marker m;
      m.header = cloud.header;
      m.ns = "ser";
      m.type = visualization_msgs::Marker::CUBE_LIST;
      m.pose.orientation.w = 1.0;
      m.scale.x = m.scale.y = filter_->energyMap()->spacing();
      m.scale.z = 0.02;
      // Below the scan and the particles (which an operator checks first), see-through over the map.
      m.pose.position.z = -0.05;
      m.color.r = 1.0f, m.color.g = 0.5f, m.color.a = 0.35f;
      std::set<uint32_t> cells(filter_->lastSer().candidate.begin(), filter_->lastSer().candidate.end());
      for (uint32_t c : cells) {
        geometry_msgs::Point p;
        p.x = filter_->energyMap()->candidates()[c].x, p.y = filter_->energyMap()->candidates()[c].y;
        m.points.push_back(p);
      }
      ser_pub_.publish(m);
    }
  }

  // Dormant: the SER of the last global localization says nothing any more (the latched marker is replaced).
  void clearSerCells() {
    visualization_msgs::Marker m;
    m.header.stamp = ros::Time::now();
    m.header.frame_id = ros_.global_frame_id;
    m.ns = "ser";
    m.action = visualization_msgs::Marker::DELETE;
    ser_pub_.publish(m);
    last_ser_publish_ = ros::Time();
  }

  void publishStatus(bool force) {
    LocalizationStatus s;
    s.header.stamp = ros::Time::now();
    s.header.frame_id = ros_.global_frame_id;
    const bool running = filter_->state() == GmclFilter::State::kRunning && filter_->estimate().valid;
    s.state = static_cast<uint8_t>(monitor_->ownState(running));
    s.publishing_tf = ros_.tf_broadcast && have_map_to_odom_ && monitor_->publishesTf() && published_tf_;
    s.match_score = static_cast<float>(filter_->estimate().match_score);
    s.localizer = "gmcl";
    s.event = event_;
    s.line_agreement = std::numeric_limits<float>::quiet_NaN();  // GMCL matches beams, not lines
    if (s.publishing_tf && !last_status_.publishing_tf) publishing_tf_since_ = s.header.stamp;
    if (s.publishing_tf) s.publishing_tf_since = publishing_tf_since_;
    if (filter_->estimate().valid) s.pose = poseMsg(s.header.stamp).pose;
    if (!filter_->hasMap()) s.message = "waiting for a map";
    else if (!running && monitor_->processesScans())
      s.message = "waiting for a usable scan" + (last_skip_.empty() ? std::string() : " (last one: " + last_skip_ + ")");
    else s.message = monitor_->describe();
    if (!event_reason_.empty()) s.message = event_reason_ + "; now " + s.message;  // why, with the event
    const bool changed = s.state != last_status_.state || s.publishing_tf != last_status_.publishing_tf ||
                         s.message != last_status_.message || !s.event.empty();
    if (!force && !changed && (s.header.stamp - last_status_.header.stamp).toSec() < 0.5) return;
    status_pub_.publish(s);
    last_status_ = s;
    event_.clear();
    event_reason_.clear();
  }

  // --- Inputs from users and the graph localizer ---
  void onInitialPose(const geometry_msgs::PoseWithCovarianceStampedConstPtr& msg) {
    if (stripSlash(msg->header.frame_id) != ros_.global_frame_id) {
      NODELET_WARN_THROTTLE(5.0, "gmcl: ignoring initialpose in frame '%s': initial poses must be in '%s'",
                            msg->header.frame_id.c_str(), ros_.global_frame_id.c_str());
      return;
    }
    const auto& p = msg->pose.pose;
    tf2::Quaternion q;
    tf2::fromMsg(p.orientation, q);
    const auto& c = msg->pose.covariance;
    if (!std::isfinite(p.position.x) || !std::isfinite(p.position.y) || q.length2() < 1e-6 || !std::isfinite(c[0] + c[7] + c[35])) {
      NODELET_WARN_THROTTLE(5.0, "gmcl: ignoring initialpose with a non-finite position, orientation or covariance");
      return;
    }
    filter_->initializeAround({p.position.x, p.position.y, tf2::getYaw(q.normalized())}, initialCovariance(c[0], c[7], c[35]));
    monitor_->onFilterReset();
    setScansEnabled(true);
    event_ = "initial pose";
    NODELET_INFO("gmcl: initial pose (%.2f, %.2f, %.2f)", p.position.x, p.position.y, tf2::getYaw(q.normalized()));
    publishStatus(true);
  }

  void watchPeer(const ros::WallTimerEvent&) {
    if (monitor_->phase() != HandoffMonitor::Phase::kDormant || peer_sub_.getNumPublishers() > 0) {
      peer_missing_since_ = ros::WallTime();
      return;
    }
    const ros::WallTime now = ros::WallTime::now();
    if (peer_missing_since_.isZero()) peer_missing_since_ = now;
    if ((now - peer_missing_since_).toSec() < 1.0) return;  // a reconnect in progress
    peer_missing_since_ = ros::WallTime();
    auto gone = boost::make_shared<LocalizationStatus>();
    gone->header.stamp = ros::Time::now();
    gone->state = LocalizationStatus::IDLE;
    gone->publishing_tf = false;
    gone->message = "graph_localizer/status has no publisher any more";
    NODELET_WARN("gmcl: dormant, but the graph localizer is gone (no publisher of graph_localizer/status): waking up");
    onPeerStatus(gone);
  }

  void onPeerStatus(const graph_localizer::LocalizationStatusConstPtr& msg) {
    const auto reaction = monitor_->onPeerStatus(ros::Time::now().toSec(), static_cast<LocalizerState>(msg->state),
                                                 msg->publishing_tf);
    if (reaction == HandoffMonitor::Reaction::kRejected) {
      filter_->requestRelocalization(filter_->estimate().pose);
      NODELET_WARN("gmcl: the graph localizer could not align the hand-off (%s); relocalizing", msg->message.c_str());
      event_ = "hand-off rejected";
      event_reason_ = "graph_localizer " + std::string(msg->state == LocalizationStatus::LOST ? "LOST" : "?") +
                      (msg->message.empty() ? "" : ": " + msg->message) + "; relocalizing";
    } else if (reaction == HandoffMonitor::Reaction::kGoDormant) {
      setScansEnabled(false);
      clearSerCells();
      NODELET_INFO("gmcl: the graph localizer is tracking; dormant");
      // Accepted: TRACKING after our hand-off; otherwise it regained track by itself while we relocalized.
      event_ = monitor_->handedOffInEpisode() ? "hand-off accepted" : "back to dormant";
    } else if (reaction == HandoffMonitor::Reaction::kWakeUp) {
      // Relocalize around the graph localizer's last pose (a slip) and over the SER (a kidnapping).
      tf2::Quaternion q;
      tf2::fromMsg(msg->pose.pose.orientation, q);
      // Only a LOST status carries the last tracked pose; IDLE (a restart, or the localizer gone) has none.
      const bool usable = msg->state == LocalizationStatus::LOST && q.length2() > 1e-6 &&
                          std::isfinite(msg->pose.pose.position.x);
      const TPose2D last = usable ? TPose2D(msg->pose.pose.position.x, msg->pose.pose.position.y, tf2::getYaw(q.normalized()))
                                  : filter_->estimate().pose;
      filter_->requestRelocalization(last);
      setScansEnabled(true);
      event_ = "woken up";
      event_reason_ = std::string("graph_localizer ") + (msg->state == LocalizationStatus::LOST ? "LOST" : "IDLE") +
                      (msg->message.empty() ? "" : ": " + msg->message);
      NODELET_INFO("gmcl: the graph localizer reports %s (%s); relocalizing from (%.2f, %.2f)",
                   msg->state == LocalizationStatus::LOST ? "LOST" : "IDLE", msg->message.c_str(), last.x, last.y);
    }
    publishStatus(true);
  }

  bool onGlobalLocalization(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    filter_->requestGlobalLocalization();
    monitor_->onFilterReset();
    setScansEnabled(true);
    event_ = "global localization";
    NODELET_INFO("gmcl: global localization requested");
    publishStatus(true);
    return true;
  }

  bool onNomotionUpdate(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    force_update_ = true;
    return true;
  }

  bool onSetMap(nav_msgs::SetMap::Request& req, nav_msgs::SetMap::Response& res) {
    res.success = applyMap(req.map, "service set_map");
    if (res.success) {
      const auto pose = boost::make_shared<geometry_msgs::PoseWithCovarianceStamped>(req.initial_pose);
      onInitialPose(pose);
    }
    return true;
  }

  GmclConfig config_;
  RosParameters ros_;
  std::unique_ptr<GmclFilter> filter_;
  std::unique_ptr<HandoffMonitor> monitor_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  ros::Subscriber scan_sub_, map_sub_, initial_pose_sub_, peer_sub_;
  ros::WallTimer peer_watch_;
  ros::WallTime peer_missing_since_;
  ros::Publisher pose_pub_, cloud_pub_, ser_pub_, handoff_pub_, status_pub_;
  ros::ServiceServer global_srv_, nomotion_srv_, set_map_srv_;
  ros::Timer map_timer_;
  std::map<std::string, std::pair<TPose2D, bool>> mounts_;
  tf2::Transform map_to_odom_, frozen_map_to_odom_;
  bool have_map_to_odom_ = false, published_tf_ = false, force_update_ = false;
  ros::Time last_ser_publish_;
  std::string last_skip_;  // why the last scan was skipped, for gmcl/status
  std::string event_, event_reason_;  // for the next gmcl/status (its event field; the reason as its message)
  ros::Time publishing_tf_since_;
  double last_scan_stamp_ = -1.0;  // of the last scan that reached the filter, to notice time going back
  std::map<std::string, ros::WallTime> last_warned_;
  LocalizationStatus last_status_;
};

}  // namespace gmcl_handoff

PLUGINLIB_EXPORT_CLASS(gmcl_handoff::GmclNodelet, nodelet::Nodelet)
