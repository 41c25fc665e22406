// The rviz panel an operator reads at a glance: who publishes map -> odom and since when, each localizer's
// state, score, line agreement and 1-sigma extent, the storey (with a selector calling switch_storey), the last
// events with their reasons, and the buttons "global localization" and "relocalize here". It reads only the
// system's own topics and services (graph_localizer/status, gmcl/status, storey, storeys).
#pragma once

#ifndef Q_MOC_RUN
#include <bim_map_server/StoreyList.h>
#include <ros/ros.h>
#include <rviz/panel.h>
#include <std_msgs/String.h>

#include "graph_localizer/LocalizationStatus.h"
#include "graph_localizer/localization_monitor.h"
#endif

class QComboBox;
class QLabel;
class QPushButton;
class QTableWidget;
class QTextBrowser;
class QTimer;

namespace graph_localizer {

class LocalizationPanel : public rviz::Panel {
  Q_OBJECT
 public:
  explicit LocalizationPanel(QWidget* parent = nullptr);
  void onInitialize() override;

 private Q_SLOTS:
  void refresh();
  void globalLocalization();
  void relocalizeHere();
  void storeyChosen(int index);

 private:
  void onStatus(const LocalizationStatus::ConstPtr& msg);
  void onStorey(const std_msgs::String::ConstPtr& msg);
  void onStoreys(const bim_map_server::StoreyList::ConstPtr& msg);
  void selectServedStorey();
  // Calls a std_srvs/Empty service if it is there; "ok", "failed" or "not available", for the event's reason.
  std::string callEmpty(const std::string& service);

  ros::NodeHandle nh_;
  ros::Subscriber graph_sub_, gmcl_sub_, storey_sub_, storeys_sub_;
  LocalizationMonitor monitor_;
  std::vector<std::string> storey_ids_;
  std::string served_storey_;

  QLabel* active_ = nullptr;
  QTableWidget* localizers_ = nullptr;
  QComboBox* storeys_ = nullptr;
  QLabel* storey_note_ = nullptr;
  QPushButton* global_ = nullptr;
  QPushButton* relocalize_ = nullptr;
  QTextBrowser* events_ = nullptr;
  QString events_html_;
  QTimer* timer_ = nullptr;
};

}  // namespace graph_localizer
