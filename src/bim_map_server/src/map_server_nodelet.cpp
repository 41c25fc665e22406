// Serves map_server maps, one or a whole storey set, with storey switching and room labels.
#include <nav_msgs/GetMap.h>
#include <nav_msgs/MapMetaData.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <std_msgs/String.h>
#include <visualization_msgs/MarkerArray.h>

#include <mutex>
#include <pluginlib/class_list_macros.hpp>

#include "bim_map_server/StoreyList.h"
#include "bim_map_server/SwitchStorey.h"
#include "bim_map_server/map_io.h"
#include "bim_map_server/ros_conversions.h"
#include "bim_map_server/storey_set.h"

namespace bim_map_server {

class MapServerNodelet : public nodelet::Nodelet {
 public:
  void onInit() override {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    pnh.param<std::string>("frame_id", frame_id_, "map");
    std::string map_yaml, storeys_index, storey;
    pnh.param<std::string>("map", map_yaml, "");
    pnh.param<std::string>("storeys", storeys_index, "");
    pnh.param<std::string>("storey", storey, "");

    map_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("map", 1, true);
    metadata_pub_ = nh.advertise<nav_msgs::MapMetaData>("map_metadata", 1, true);
    labels_pub_ = nh.advertise<visualization_msgs::MarkerArray>("room_labels", 1, true);
    storey_pub_ = nh.advertise<std_msgs::String>("storey", 1, true);
    storeys_pub_ = nh.advertise<StoreyList>("storeys", 1, true);
    static_map_srv_ = nh.advertiseService("static_map", &MapServerNodelet::onStaticMap, this);
    switch_srv_ = nh.advertiseService("switch_storey", &MapServerNodelet::onSwitchStorey, this);

    if (map_yaml.empty() == storeys_index.empty()) {
      NODELET_ERROR("map server: set exactly one of ~map (a map_server yaml) or ~storeys (an ifc2ogm "
                    "<model>.storeys.yaml); serving no map");
      return;
    }
    try {
      set_ = storeys_index.empty() ? singleMapStoreySet(map_yaml) : loadStoreySet(storeys_index);
    } catch (const MapLoadError& e) {
      NODELET_ERROR("map server: %s; serving no map", e.what());
      return;
    }
    StoreyList list;
    for (const StoreyInfo& info : set_.storeys) {
      list.ids.push_back(info.id);
      list.names.push_back(info.name);
      list.elevations.push_back(info.elevation);
    }
    storeys_pub_.publish(list);
    int index = storey.empty() ? set_.defaultStorey() : set_.find(storey);
    if (index < 0) {
      NODELET_ERROR("map server: storey '%s' is not in '%s' (available: %s); serving the default storey",
                    storey.c_str(), set_.index_path.c_str(), set_.listing().c_str());
      index = set_.defaultStorey();
    }
    std::string message;
    if (!serveStorey(index, &message)) NODELET_ERROR("map server: %s; serving no map", message.c_str());
  }

 private:
  // Loads storey `index` and publishes it; the previously served map stays when loading fails.
  bool serveStorey(int index, std::string* message) {
    const StoreyInfo& info = set_.storeys.at(index);
    OccupancyMap map;
    try {
      map = loadMap(info.map_yaml);
    } catch (const MapLoadError& e) {
      *message = e.what();
      return false;
    }
    StoreySemantics semantics;
    if (!info.semantics_json.empty()) {
      try {
        semantics = loadSemantics(info.semantics_json);
      } catch (const MapLoadError& e) {
        NODELET_WARN("map server: %s; no room labels for storey %s", e.what(), info.id.c_str());
      }
    }
    const ros::Time stamp = ros::Time::now();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      map_msg_ = toOccupancyGridMsg(map, frame_id_, stamp);
      current_ = index;
      have_map_ = true;
    }
    map_pub_.publish(map_msg_);
    metadata_pub_.publish(map_msg_.info);
    labels_pub_.publish(toRoomMarkers(semantics, frame_id_, stamp));
    std_msgs::String s;
    s.data = info.id;
    storey_pub_.publish(s);
    *message = "serving storey '" + info.name + "' (" + info.id + "): " + std::to_string(map.width) + " x " +
               std::to_string(map.height) + " cells at " + std::to_string(map.resolution) + " m from " + info.map_yaml;
    NODELET_INFO("map server: %s, %zu rooms", message->c_str(), semantics.spaces.size());
    return true;
  }

  bool onStaticMap(nav_msgs::GetMap::Request&, nav_msgs::GetMap::Response& res) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!have_map_) {
      NODELET_WARN_THROTTLE(5.0, "map server: static_map requested but no map is loaded");
      return false;
    }
    res.map = map_msg_;
    return true;
  }

  bool onSwitchStorey(SwitchStorey::Request& req, SwitchStorey::Response& res) {
    const int index = set_.find(req.storey);
    if (index < 0) {
      res.success = false;
      res.message = "no storey '" + req.storey + "'; available: " + set_.listing();
    } else {
      res.success = serveStorey(index, &res.message);
    }
    if (!res.success) NODELET_ERROR("map server: switch_storey: %s", res.message.c_str());
    std::lock_guard<std::mutex> lock(mutex_);
    res.storey = current_ >= 0 ? set_.storeys[current_].id : "";
    return true;
  }

  std::string frame_id_;
  StoreySet set_;
  std::mutex mutex_;
  nav_msgs::OccupancyGrid map_msg_;
  bool have_map_ = false;
  int current_ = -1;
  ros::Publisher map_pub_, metadata_pub_, labels_pub_, storey_pub_, storeys_pub_;
  ros::ServiceServer static_map_srv_, switch_srv_;
};

}  // namespace bim_map_server

PLUGINLIB_EXPORT_CLASS(bim_map_server::MapServerNodelet, nodelet::Nodelet)
