#include "localization_panel.h"

#include <bim_map_server/SwitchStorey.h>
#include <rviz/tool.h>
#include <rviz/tool_manager.h>
#include <rviz/visualization_manager.h>
#include <std_srvs/Empty.h>

#include <QComboBox>
#include <QFont>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPushButton>
#include <QTableWidget>
#include <QTextBrowser>
#include <QTimer>
#include <QVBoxLayout>

#include "status_conversion.h"

namespace graph_localizer {

namespace {

const QStringList kRowLabels = {"state", "score", "lines", "1σ x", "1σ y", "1σ yaw"};

QString html(const std::string& text) { return QString::fromStdString(text).toHtmlEscaped(); }

void setCell(QTableWidget* t, int row, int column, const std::string& text, bool bold = false) {
  auto* item = t->item(row, column);
  if (!item) {
    item = new QTableWidgetItem;
    t->setItem(row, column, item);
  }
  item->setText(QString::fromStdString(text));
  item->setToolTip(QString::fromStdString(text));
  QFont f = item->font();
  f.setBold(bold);
  item->setFont(f);
}

}  // namespace

LocalizationPanel::LocalizationPanel(QWidget* parent) : rviz::Panel(parent) {
  auto* layout = new QVBoxLayout(this);
  active_ = new QLabel("no localizer status received yet", this);
  QFont bold = active_->font();
  bold.setBold(true);
  active_->setFont(bold);
  active_->setWordWrap(true);
  layout->addWidget(active_);

  // One column per localizer (a narrow dock has room for two columns, not for seven).
  localizers_ = new QTableWidget(kRowLabels.size(), 0, this);
  localizers_->setVerticalHeaderLabels(kRowLabels);
  localizers_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  localizers_->setSelectionMode(QAbstractItemView::NoSelection);
  localizers_->setFocusPolicy(Qt::NoFocus);
  localizers_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  const int row_height = localizers_->fontMetrics().height() + 6;
  localizers_->verticalHeader()->setSectionResizeMode(QHeaderView::Fixed);
  localizers_->verticalHeader()->setDefaultSectionSize(row_height);
  localizers_->setVerticalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  localizers_->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  localizers_->horizontalHeader()->setFixedHeight(row_height + 2);
  localizers_->setFixedHeight((kRowLabels.size() + 1) * row_height + 2 * localizers_->frameWidth() + 8);
  layout->addWidget(localizers_);

  auto* storey_row = new QHBoxLayout;
  storey_row->addWidget(new QLabel("storey", this));
  storeys_ = new QComboBox(this);
  storeys_->setToolTip("switch_storey: the map server, GMCL and the graph localizer change storey together");
  storeys_->setEnabled(false);
  storey_row->addWidget(storeys_, 1);
  layout->addLayout(storey_row);
  storey_note_ = new QLabel("(waiting for the storeys topic)", this);
  storey_row->addWidget(storey_note_);

  auto* buttons = new QHBoxLayout;
  global_ = new QPushButton("global localization", this);
  global_->setToolTip("GMCL's global_localization (and the graph localizer's): find the robot on the whole map");
  relocalize_ = new QPushButton("relocalize here", this);
  relocalize_->setToolTip("arms 2D Pose Estimate: click and drag the robot's pose on the map (/initialpose, read by "
                          "both localizers)");
  buttons->addWidget(global_);
  buttons->addWidget(relocalize_);
  layout->addLayout(buttons);

  layout->addWidget(new QLabel("last events (newest first)", this));
  events_ = new QTextBrowser(this);
  events_->setOpenLinks(false);
  events_->setMinimumHeight(8 * events_->fontMetrics().height());
  layout->addWidget(events_, 1);

  connect(global_, SIGNAL(clicked()), this, SLOT(globalLocalization()));
  connect(relocalize_, SIGNAL(clicked()), this, SLOT(relocalizeHere()));
  connect(storeys_, SIGNAL(activated(int)), this, SLOT(storeyChosen(int)));  // the operator's choice only
  timer_ = new QTimer(this);
  connect(timer_, SIGNAL(timeout()), this, SLOT(refresh()));
}

void LocalizationPanel::onInitialize() {
  // rviz spins the global callback queue in its GUI thread: the callbacks and the widgets share one thread.
  graph_sub_ = nh_.subscribe("graph_localizer/status", 20, &LocalizationPanel::onStatus, this);
  gmcl_sub_ = nh_.subscribe("gmcl/status", 20, &LocalizationPanel::onStatus, this);
  storey_sub_ = nh_.subscribe("storey", 2, &LocalizationPanel::onStorey, this);
  storeys_sub_ = nh_.subscribe("storeys", 2, &LocalizationPanel::onStoreys, this);
  timer_->start(250);
  ROS_INFO("localization panel: listening to %s, %s, %s, %s", graph_sub_.getTopic().c_str(),
           gmcl_sub_.getTopic().c_str(), storey_sub_.getTopic().c_str(), storeys_sub_.getTopic().c_str());
}

void LocalizationPanel::onStatus(const LocalizationStatus::ConstPtr& msg) { monitor_.addReport(toStatusReport(*msg)); }

void LocalizationPanel::onStorey(const std_msgs::String::ConstPtr& msg) {
  served_storey_ = msg->data;
  monitor_.setStorey(msg->data);
  selectServedStorey();
}

void LocalizationPanel::onStoreys(const bim_map_server::StoreyList::ConstPtr& msg) {
  storeys_->clear();
  storey_ids_.clear();
  for (size_t i = 0; i < msg->ids.size(); ++i) {
    const std::string name = i < msg->names.size() ? msg->names[i] : msg->ids[i];
    storeys_->addItem(QString::fromStdString(name == msg->ids[i] ? name : name + " (" + msg->ids[i] + ")"));
    storey_ids_.push_back(msg->ids[i]);
  }
  storeys_->setEnabled(storey_ids_.size() > 1);
  storey_note_->setText(storey_ids_.size() > 1 ? "" : "(only one)");
  storey_note_->setVisible(storey_ids_.size() <= 1);
  selectServedStorey();
}

void LocalizationPanel::selectServedStorey() {
  for (size_t i = 0; i < storey_ids_.size(); ++i)
    if (storey_ids_[i] == served_storey_) storeys_->setCurrentIndex(static_cast<int>(i));
}

void LocalizationPanel::storeyChosen(int index) {
  if (index < 0 || index >= static_cast<int>(storey_ids_.size()) || storey_ids_[index] == served_storey_) return;
  bim_map_server::SwitchStorey srv;
  srv.request.storey = storey_ids_[index];
  const double now = ros::Time::now().toSec();
  if (!ros::service::exists("switch_storey", false)) {
    monitor_.addOperatorEvent(now, "switch storey to " + srv.request.storey, "no switch_storey service");
  } else if (!ros::service::call("switch_storey", srv)) {
    monitor_.addOperatorEvent(now, "switch storey to " + srv.request.storey, "the switch_storey call failed");
  } else {
    monitor_.addOperatorEvent(now, "switch storey to " + srv.request.storey,
                              (srv.response.success ? "" : "refused: ") + srv.response.message);
  }
  selectServedStorey();  // the selector follows /storey, which the map server republishes on success
  refresh();
}

std::string LocalizationPanel::callEmpty(const std::string& service) {
  if (!ros::service::exists(service, false)) return "not available";
  std_srvs::Empty srv;
  return ros::service::call(service, srv) ? "ok" : "failed";
}

void LocalizationPanel::globalLocalization() {
  // Both: GMCL spreads its particles over the map; the graph localizer stops trusting its pose and searches too
  // (else it would keep tracking a wrong pose and ignore GMCL's hand-off).
  const std::string gmcl = callEmpty("global_localization");
  const std::string graph = callEmpty("graph_localizer/global_localization");
  monitor_.addOperatorEvent(ros::Time::now().toSec(), "global localization",
                            "gmcl global_localization: " + gmcl + ", graph_localizer/global_localization: " + graph);
  refresh();
}

void LocalizationPanel::relocalizeHere() {
  rviz::ToolManager* tools = vis_manager_ ? vis_manager_->getToolManager() : nullptr;
  if (!tools) return;
  rviz::Tool* pose_tool = nullptr;
  for (int i = 0; i < tools->numTools(); ++i)
    if (tools->getTool(i)->getClassId() == "rviz/SetInitialPose") pose_tool = tools->getTool(i);
  if (!pose_tool) pose_tool = tools->addTool("rviz/SetInitialPose");
  if (!pose_tool) {
    monitor_.addOperatorEvent(ros::Time::now().toSec(), "relocalize here", "rviz has no 2D Pose Estimate tool");
    refresh();
    return;
  }
  tools->setCurrentTool(pose_tool);
  monitor_.addOperatorEvent(ros::Time::now().toSec(), "relocalize here",
                            "2D Pose Estimate armed: click the robot's position and drag its heading");
  refresh();
}

void LocalizationPanel::refresh() {
  const double now = ros::Time::now().toSec();
  active_->setText(QString::fromStdString(monitor_.activeSummary(now)));

  const auto rows = monitor_.localizerRows();
  localizers_->setColumnCount(static_cast<int>(rows.size()));
  for (size_t i = 0; i < rows.size(); ++i) {
    const LocalizerRow& r = rows[i];
    const int column = static_cast<int>(i);
    auto* header = new QTableWidgetItem(QString::fromStdString(r.active ? r.localizer + " ★" : r.localizer));
    header->setToolTip(QString::fromStdString(r.active ? "publishes map -> odom; " + r.message : r.message));
    localizers_->setHorizontalHeaderItem(column, header);
    int row = 0;
    for (const std::string* cell : {&r.state, &r.score, &r.line_agreement, &r.sigma_x, &r.sigma_y, &r.sigma_yaw})
      setCell(localizers_, row++, column, *cell, r.active);
    localizers_->item(0, column)->setToolTip(QString::fromStdString(r.message));
  }

  QString text;
  for (const EventRow& e : monitor_.eventRows()) {
    text += "<p style='margin:0 0 4px 0'><span style='color:#555'>" + html(e.time) + "</span> " + html(e.source) +
            " <b>" + html(e.what) + "</b>";
    if (!e.reason.empty()) text += "<br/><span style='color:#333'>&nbsp;&nbsp;" + html(e.reason) + "</span>";
    text += "</p>";
  }
  if (text != events_html_) {  // setHtml resets the scroll position: only when something changed
    events_->setHtml(text);
    events_html_ = text;
  }
}

}  // namespace graph_localizer

#include <pluginlib/class_list_macros.hpp>
PLUGINLIB_EXPORT_CLASS(graph_localizer::LocalizationPanel, rviz::Panel)
