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

#include "bim_map_server/StoreyList.h"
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

// A PNG whose header declares 100000 x 100000 grey pixels, with an empty IDAT.
std::string hugePng() {
  auto crc = [](const std::string& bytes) {
    uint32_t c = 0xffffffffu;
    for (unsigned char b : bytes) {
      c ^= b;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
  };
  auto be32 = [](uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
                       static_cast<char>(v)};
  };
  auto chunk = [&](const std::string& body) { return be32(body.size() - 4) + body + be32(crc(body)); };
  return "\x89PNG\r\n\x1a\n" + chunk("IHDR" + be32(100000) + be32(100000) + std::string("\x08\0\0\0\0", 5)) +
         chunk("IDAT") + chunk("IEND");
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
  // Images the decoder cannot take: a PGM cut short, a PNG header declaring 100000 x 100000 pixels (OpenCV threw
  // from imread, which took the manager down), and a storey set whose second storey is the cut PGM.
  const std::string yaml_tail = "\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  std::ofstream(g_dir + "/cut.pgm", std::ios::binary) << "P5\n60 40\n255\n" << std::string(1200, '\xfe');
  std::ofstream(g_dir + "/cut.yaml") << "image: cut.pgm" << yaml_tail;
  std::ofstream(g_dir + "/huge.png", std::ios::binary) << hugePng();
  std::ofstream(g_dir + "/huge.yaml") << "image: huge.png" << yaml_tail;
  std::ofstream(g_dir + "/mixed.storeys.yaml")
      << "model: mixed\nstoreys:\n  - {name: Ground, id: L0, elevation: 0.0, map: house_L0.yaml}\n"
      << "  - {name: Cut, id: C, elevation: 3.0, map: cut.yaml}\n";
}

bool loadNodelet(const std::string& name, const std::map<std::string, std::string>& params) {
  ros::NodeHandle nh;
  for (const auto& kv : params) nh.setParam("/" + name + "/" + kv.first, kv.second);
  ros::ServiceClient client = nh.serviceClient<nodelet::NodeletLoad>("/manager/load_nodelet");
  if (!client.waitForExistence(ros::Duration(20.0))) return false;
  nodelet::NodeletLoad srv;
  srv.request.name = "/" + name;
  srv.request.type = "bim_map_server/MapServerNodelet";
  srv.request.remap_source_args = {"map", "map_metadata", "static_map", "switch_storey", "room_labels", "storey",
                                   "storeys"};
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

TEST(MapServerNodelet, ListsTheStoreysItCanSwitchTo) {
  auto list = waitFor<bim_map_server::StoreyList>("/ms/storeys");  // loaded by the test above
  ASSERT_TRUE(list);
  EXPECT_EQ(list->ids, (std::vector<std::string>{"L0", "L1"}));
  EXPECT_EQ(list->names, (std::vector<std::string>{"Ground", "Upper"}));
  EXPECT_EQ(list->elevations, (std::vector<double>{0.0, 3.0}));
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

TEST(MapServerNodelet, ImagesThatCannotBeDecodedLeaveTheManagerAlive) {
  ros::NodeHandle nh;
  ros::ServiceClient list = nh.serviceClient<nodelet::NodeletList>("/manager/list");
  nodelet::NodeletList before;
  ASSERT_TRUE(list.call(before));
  for (const char* name : {"cut", "huge"}) {
    ASSERT_TRUE(loadNodelet(name, {{"map", g_dir + "/" + name + ".yaml"}}));
    ros::ServiceClient map = nh.serviceClient<nav_msgs::GetMap>(std::string("/") + name + "/static_map");
    ASSERT_TRUE(map.waitForExistence(ros::Duration(10.0)));
    nav_msgs::GetMap srv;
    EXPECT_FALSE(map.call(srv)) << name << " served a map";
  }
  nodelet::NodeletList after;
  ASSERT_TRUE(list.call(after));
  EXPECT_EQ(after.response.nodelets.size(), before.response.nodelets.size() + 2);

  // Switching to a storey whose image is cut short fails, naming the file; the last good storey stays served.
  ASSERT_TRUE(loadNodelet("mixed", {{"storeys", g_dir + "/mixed.storeys.yaml"}}));
  ASSERT_TRUE(waitFor<nav_msgs::OccupancyGrid>("/mixed/map"));
  ros::ServiceClient client = nh.serviceClient<bim_map_server::SwitchStorey>("/mixed/switch_storey");
  ASSERT_TRUE(client.waitForExistence(ros::Duration(10.0)));
  bim_map_server::SwitchStorey srv;
  srv.request.storey = "Cut";
  ASSERT_TRUE(client.call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("cut.pgm' is truncated or inconsistent"), std::string::npos) << srv.response.message;
  EXPECT_EQ(srv.response.storey, "L0");
  auto grid = waitFor<nav_msgs::OccupancyGrid>("/mixed/map");
  ASSERT_TRUE(grid);
  expectEqualsImage(*grid, cv::imread(g_dir + "/house_L0.pgm", cv::IMREAD_UNCHANGED));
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
