// graph_localizer/LocalizationStatus -> the monitor's StatusReport (shared by the rviz panel and display).
#pragma once

#include <tf2/utils.h>

#include <cmath>

#include "graph_localizer/LocalizationStatus.h"
#include "graph_localizer/localization_monitor.h"

namespace graph_localizer {

inline StatusReport toStatusReport(const LocalizationStatus& msg) {
  StatusReport r;
  r.localizer = msg.localizer;
  r.stamp = msg.header.stamp.toSec();
  r.state = msg.state;
  r.publishing_tf = msg.publishing_tf;
  r.publishing_tf_since = msg.publishing_tf_since.toSec();
  r.match_score = msg.match_score;
  r.line_agreement = msg.line_agreement;
  r.x = msg.pose.pose.position.x;
  r.y = msg.pose.pose.position.y;
  const auto& q = msg.pose.pose.orientation;
  r.yaw = q.x == 0.0 && q.y == 0.0 && q.z == 0.0 && q.w == 0.0 ? 0.0 : tf2::getYaw(q);
  // AMCL's layout of the 6 x 6 (x, y, z, roll, pitch, yaw) covariance: x, y, yaw.
  const int idx[3] = {0, 1, 5};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.covariance[i * 3 + j] = msg.pose.covariance[idx[i] * 6 + idx[j]];
  r.event = msg.event;
  r.message = msg.message;
  return r;
}

}  // namespace graph_localizer
