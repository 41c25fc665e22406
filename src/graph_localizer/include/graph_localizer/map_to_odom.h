// The hand-over protocol's rule for map -> odom (graph_localizer/LocalizationStatus: GMCL and the graph
// localizer take turns publishing it): one publisher per stamp, stamps going forward. ROS-side, header-only:
// both nodelets publish through it.
#pragma once

#include <geometry_msgs/TransformStamped.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>

namespace graph_localizer {

// Sends `t` unless the buffer already holds map -> odom at its stamp or later (at a hand-over the other
// localizer may have published this scan's map -> odom before its status said so); whether it was sent.
inline bool sendMapToOdomIfNewer(tf2_ros::TransformBroadcaster& broadcaster, const tf2_ros::Buffer& buffer,
                                 const geometry_msgs::TransformStamped& t) {
  try {
    if (buffer.lookupTransform(t.header.frame_id, t.child_frame_id, ros::Time(0)).header.stamp >= t.header.stamp)
      return false;
  } catch (const tf2::TransformException&) {  // nothing published yet
  }
  broadcaster.sendTransform(t);
  return true;
}

}  // namespace graph_localizer
