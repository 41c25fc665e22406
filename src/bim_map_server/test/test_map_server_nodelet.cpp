// The map server nodelet inside a real manager: served cells, static_map, storey switching, bad input.
#include <gtest/gtest.h>
#include <nav_msgs/GetMap.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nodelet/NodeletList.h>
#include <nodelet/NodeletLoad.h>
#include <ros/ros.h>
#include <ros/topic.h>
#include <std_msgs/String.h>
#include <visualization_msgs/MarkerArray.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bim_map_server/SwitchStorey.h"

namespace fs = std::filesystem;

namespace {

std::string g_dir;

// A storey image whose pixels encode the storey: a free room with an occupied frame, an unknown outside,
// and a `marker` column of occupied cells so storeys differ.
cv::Mat storeyImage(int marker) {
  cv::Mat img(40, 60, CV_8UC1, cv::Scalar(205));
  cv::rectangle(img, cv::Rect(5, 5, 50, 30), cv::Scalar(254), cv::FILLED);
  cv::rectangle(img, cv::Rect(5, 5, 50, 30), cv::Scalar(0), 1);
  cv::line(img, cv::Point(marker, 10), cv::Point(marker, 20), cv::Scalar(0));
  return img;
}

void writeFixture() {
  char tmpl[] = "/tmp/bim_map_server_test_XXXXXX";
  g_dir = mkdtemp(tmpl);
  for (int k = 0; k < 2; ++k) {
    const std::string stem = g_dir + "/house_L" + std::to_string(k);
    cv::imwrite(stem + ".pgm", storeyImage(10 + 20 * k));
    std::ofstream(stem + ".yaml") << "image: house_L" << k << ".pgm\nresolution: 0.05\norigin: [-1.0, -0.5, 0.0]\n"
                                  << "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  }
  std::ofstream(g_dir + "/house_L1.json")
      << R"({"storey": {"name": "Upper", "elevation": 3.0}, "spaces": [{"guid": "g1", "name": "R1",
      "long_name": "Lab", "centroid": [0.5, 0.5], "polygon": [[0,0],[1,0],[1,1],[0,1]]}], "doors": [], "windows": []})";
  std::ofstream(g_dir + "/house.storeys.yaml")
      << "model: house\nstoreys:\n"
      << "  - {name: Ground, id: L0, elevation: 0.0, map: house_L0.yaml}\n"
      << "  - {name: Upper, id: L1, elevation: 3.0, map: house_L1.yaml, semantics: house_L1.json}\n";
  std::ofstream(g_dir + "/broken.yaml") << "image: [this is not\n";
}

bool loadNodelet(const std::string& name, const std::map<std::string, std::string>& params) {
  ros::NodeHandle nh;
  for (const auto& kv : params) nh.setParam("/" + name + "/" + kv.first, kv.second);
  ros::ServiceClient client = nh.serviceClient<nodelet::NodeletLoad>("/manager/load_nodelet");
  if (!client.waitForExistence(ros::Duration(20.0))) return false;
  nodelet::NodeletLoad srv;
  srv.request.name = "/" + name;
  srv.request.type = "bim_map_server/MapServerNodelet";
  srv.request.remap_source_args = {"map", "map_metadata", "static_map", "switch_storey", "room_labels", "storey"};
  for (const auto& topic : srv.request.remap_source_args) srv.request.remap_target_args.push_back("/" + name + "/" + topic);
  return client.call(srv) && srv.response.success;
}

// Waits for the next message on a latched topic.
template <class M>
boost::shared_ptr<const M> waitFor(const std::string& topic, double timeout = 10.0) {
  return ros::topic::waitForMessage<M>(topic, ros::Duration(timeout));
}

// The expected OccupancyGrid value of image pixel (row, col), by map_server's trinary rule.
int8_t expectedCell(const cv::Mat& img, int row, int col) {
  const double p = (255.0 - img.at<uint8_t>(row, col)) / 255.0;
  return p > 0.65 ? 100 : (p < 0.196 ? 0 : -1);
}

void expectEqualsImage(const nav_msgs::OccupancyGrid& grid, const cv::Mat& img) {
  ASSERT_EQ(static_cast<int>(grid.info.width), img.cols);
  ASSERT_EQ(static_cast<int>(grid.info.height), img.rows);
  int mismatches = 0;
  for (int row = 0; row < img.rows; ++row)
    for (int col = 0; col < img.cols; ++col)
      if (grid.data[(img.rows - 1 - row) * img.cols + col] != expectedCell(img, row, col)) ++mismatches;
  EXPECT_EQ(mismatches, 0);
}

}  // namespace

TEST(MapServerNodelet, ServesTheDefaultStoreyCellForCell) {
  ASSERT_TRUE(loadNodelet("ms", {{"storeys", g_dir + "/house.storeys.yaml"}}));
  auto grid = waitFor<nav_msgs::OccupancyGrid>("/ms/map");
  ASSERT_TRUE(grid);
  EXPECT_EQ(grid->header.frame_id, "map");
  EXPECT_FLOAT_EQ(grid->info.resolution, 0.05f);
  EXPECT_DOUBLE_EQ(grid->info.origin.position.x, -1.0);
  EXPECT_DOUBLE_EQ(grid->info.origin.position.y, -0.5);
  expectEqualsImage(*grid, cv::imread(g_dir + "/house_L0.pgm", cv::IMREAD_UNCHANGED));
  auto storey = waitFor<std_msgs::String>("/ms/storey");
  ASSERT_TRUE(storey);
  EXPECT_EQ(storey->data, "L0");
}

TEST(MapServerNodelet, StaticMapAnswersWithTheServedMap) {
  ros::NodeHandle nh;
  ros::ServiceClient client = nh.serviceClient<nav_msgs::GetMap>("/ms/static_map");
  ASSERT_TRUE(client.waitForExistence(ros::Duration(10.0)));
  nav_msgs::GetMap srv;
  ASSERT_TRUE(client.call(srv));
  expectEqualsImage(srv.response.map, cv::imread(g_dir + "/house_L0.pgm", cv::IMREAD_UNCHANGED));
}

TEST(MapServerNodelet, SwitchingStoreysRepublishesTheLatchedMapAndLabels) {
  ros::NodeHandle nh;
  ros::ServiceClient client = nh.serviceClient<bim_map_server::SwitchStorey>("/ms/switch_storey");
  ASSERT_TRUE(client.waitForExistence(ros::Duration(10.0)));
  bim_map_server::SwitchStorey srv;
  srv.request.storey = "Upper";  // by name
  ASSERT_TRUE(client.call(srv));
  EXPECT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_EQ(srv.response.storey, "L1");
  // A new subscriber gets the latched new storey.
  auto grid = waitFor<nav_msgs::OccupancyGrid>("/ms/map");
  ASSERT_TRUE(grid);
  expectEqualsImage(*grid, cv::imread(g_dir + "/house_L1.pgm", cv::IMREAD_UNCHANGED));
  auto labels = waitFor<visualization_msgs::MarkerArray>("/ms/room_labels");
  ASSERT_TRUE(labels);
  bool found = false;
  for (const auto& m : labels->markers) found |= m.type == visualization_msgs::Marker::TEXT_VIEW_FACING && m.text == "Lab";
  EXPECT_TRUE(found);

  srv.request.storey = "Basement";
  ASSERT_TRUE(client.call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("Ground (L0)"), std::string::npos) << srv.response.message;
  EXPECT_EQ(srv.response.storey, "L1");  // still serving the last good storey
}

TEST(MapServerNodelet, MalformedYamlLeavesTheManagerAlive) {
  ASSERT_TRUE(loadNodelet("bad", {{"map", g_dir + "/broken.yaml"}}));
  ros::NodeHandle nh;
  // The broken instance serves nothing...
  ros::ServiceClient bad = nh.serviceClient<nav_msgs::GetMap>("/bad/static_map");
  ASSERT_TRUE(bad.waitForExistence(ros::Duration(10.0)));
  nav_msgs::GetMap srv;
  EXPECT_FALSE(bad.call(srv));
  // ...while the manager and the good instance keep working.
  ros::ServiceClient list = nh.serviceClient<nodelet::NodeletList>("/manager/list");
  nodelet::NodeletList l;
  ASSERT_TRUE(list.call(l));
  EXPECT_EQ(l.response.nodelets.size(), 2u);
  ros::ServiceClient good = nh.serviceClient<nav_msgs::GetMap>("/ms/static_map");
  EXPECT_TRUE(good.call(srv));
  // A missing image is reported the same way.
  ASSERT_TRUE(loadNodelet("missing", {{"map", g_dir + "/nothere.yaml"}}));
  ASSERT_TRUE(list.call(l));
  EXPECT_EQ(l.response.nodelets.size(), 3u);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_map_server_nodelet");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  writeFixture();
  const int result = RUN_ALL_TESTS();
  fs::remove_all(g_dir);
  return result;
}
