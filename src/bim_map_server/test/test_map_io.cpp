#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "bim_map_server/map_io.h"

using namespace bim_map_server;
namespace fs = std::filesystem;

namespace {

class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/bim_map_io_XXXXXX";
    path_ = mkdtemp(tmpl);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (fs::path(path_) / name).string(); }
  size_t entries() const { return std::distance(fs::directory_iterator(path_), fs::directory_iterator{}); }

 private:
  std::string path_;
};

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string yamlFor(const std::string& image, const std::string& extra = "") {
  return "image: " + image + "\nresolution: 0.1\norigin: [1.0, -2.0, 0.0]\nnegate: 0\n"
         "occupied_thresh: 0.65\nfree_thresh: 0.196\n" + extra;
}

// A 3 x 2 grey image: top row free / occupied / unknown, bottom row 0 / 128 / 255.
void writeTestImage(const std::string& path) {
  cv::Mat img(2, 3, CV_8UC1);
  img.at<uint8_t>(0, 0) = 254;
  img.at<uint8_t>(0, 1) = 0;
  img.at<uint8_t>(0, 2) = 205;
  img.at<uint8_t>(1, 0) = 0;
  img.at<uint8_t>(1, 1) = 128;
  img.at<uint8_t>(1, 2) = 255;
  ASSERT_TRUE(cv::imwrite(path, img));
}

}  // namespace

TEST(MapIo, TrinaryImageRowsAreFlippedAndThresholded) {
  TempDir dir;
  writeTestImage(dir.file("m.pgm"));
  write(dir.file("m.yaml"), yamlFor("m.pgm"));
  const OccupancyMap map = loadMap(dir.file("m.yaml"));
  ASSERT_EQ(map.width, 3);
  ASSERT_EQ(map.height, 2);
  EXPECT_DOUBLE_EQ(map.resolution, 0.1);
  EXPECT_DOUBLE_EQ(map.origin_x, 1.0);
  EXPECT_DOUBLE_EQ(map.origin_y, -2.0);
  // Image row 0 is the top: grid row 1.
  EXPECT_EQ(map.at(0, 1), kFree);
  EXPECT_EQ(map.at(1, 1), kOccupied);
  EXPECT_EQ(map.at(2, 1), kUnknown);
  EXPECT_EQ(map.at(0, 0), kOccupied);
  EXPECT_EQ(map.at(1, 0), kUnknown);  // p = 0.498: between the thresholds
  EXPECT_EQ(map.at(2, 0), kFree);
}

TEST(MapIo, NegateInvertsTheImage) {
  TempDir dir;
  writeTestImage(dir.file("m.png"));
  write(dir.file("m.yaml"), "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n"
                            "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
  const OccupancyMap map = loadMap(dir.file("m.yaml"));
  EXPECT_EQ(map.at(0, 1), kOccupied);  // 254 negated is dark
  EXPECT_EQ(map.at(1, 1), kFree);
  EXPECT_EQ(map.at(2, 0), kOccupied);
}

TEST(MapIo, ScaleModeGradesBetweenThresholds) {
  TempDir dir;
  writeTestImage(dir.file("m.pgm"));
  write(dir.file("m.yaml"), yamlFor("m.pgm", "mode: scale\n"));
  const OccupancyMap map = loadMap(dir.file("m.yaml"));
  const int v = map.at(1, 0);  // p = 127/255
  EXPECT_GT(v, 1);
  EXPECT_LT(v, 99);
  EXPECT_NEAR(v, 1 + 98 * (127.0 / 255.0 - 0.196) / (0.65 - 0.196), 1.0);
  EXPECT_EQ(map.at(1, 1), kOccupied);
}

TEST(MapIo, RawModeKeepsPixelValues) {
  TempDir dir;
  cv::Mat img(1, 3, CV_8UC1);
  img.at<uint8_t>(0, 0) = 0;
  img.at<uint8_t>(0, 1) = 42;
  img.at<uint8_t>(0, 2) = 100;
  ASSERT_TRUE(cv::imwrite(dir.file("m.pgm"), img));
  write(dir.file("m.yaml"), yamlFor("m.pgm", "mode: raw\n"));
  const OccupancyMap map = loadMap(dir.file("m.yaml"));
  EXPECT_EQ(map.at(0, 0), 0);
  EXPECT_EQ(map.at(1, 0), 42);
  EXPECT_EQ(map.at(2, 0), 100);
}

TEST(MapIo, ColourImagesAreAveraged) {
  TempDir dir;
  cv::Mat img(1, 2, CV_8UC3, cv::Scalar(254, 254, 254));
  img.at<cv::Vec3b>(0, 1) = cv::Vec3b(0, 0, 30);
  ASSERT_TRUE(cv::imwrite(dir.file("m.png"), img));
  write(dir.file("m.yaml"), yamlFor("m.png"));
  const OccupancyMap map = loadMap(dir.file("m.yaml"));
  EXPECT_EQ(map.at(0, 0), kFree);
  EXPECT_EQ(map.at(1, 0), kOccupied);
}

TEST(MapIo, LoadsTheOriginalProjectsUnusualResolution) {
  const OccupancyMap map = loadMap(std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml");
  EXPECT_EQ(map.width, 771);
  EXPECT_EQ(map.height, 771);
  EXPECT_DOUBLE_EQ(map.resolution, 0.035323);
  EXPECT_DOUBLE_EQ(map.origin_x, -13.1);
  EXPECT_DOUBLE_EQ(map.origin_y, -15.4);
  EXPECT_GT(map.count(kFree), 100000u);
  EXPECT_GT(map.count(kOccupied), 5000u);
  const OccupancyMap gazebo = loadMap(std::string(SHARED_DATA_DIR) + "/ogm/gazeboMap.yaml");
  EXPECT_EQ(gazebo.width, 700);
  EXPECT_DOUBLE_EQ(gazebo.resolution, 0.05);
}

TEST(MapIo, SaveThenLoadRoundTripsTrinaryCells) {
  TempDir dir;
  OccupancyMap map(5, 4, 0.035323, -13.1, 7.25, kUnknown);
  map.at(0, 0) = kFree;
  map.at(4, 3) = kOccupied;
  map.at(2, 1) = kFree;
  saveMap(map, dir.file("out"));
  const OccupancyMap back = loadMap(dir.file("out.yaml"));
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.height, 4);
  EXPECT_DOUBLE_EQ(back.resolution, 0.035323);
  EXPECT_DOUBLE_EQ(back.origin_x, -13.1);
  EXPECT_DOUBLE_EQ(back.origin_y, 7.25);
  EXPECT_EQ(back.data, map.data);
  // Exactly the two files: no temporaries left behind.
  EXPECT_EQ(dir.entries(), 2u);
  // map_server's conventional pixel values.
  const cv::Mat img = cv::imread(dir.file("out.pgm"), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(img.at<uint8_t>(3, 0), 254);
  EXPECT_EQ(img.at<uint8_t>(0, 4), 0);
  EXPECT_EQ(img.at<uint8_t>(0, 0), 205);
}

TEST(MapIo, CellCentresAndWorldLookupsAgree) {
  OccupancyMap map(10, 10, 0.5, -2.0, 3.0);
  double wx, wy;
  map.cellCenter(3, 7, &wx, &wy);
  EXPECT_DOUBLE_EQ(wx, -2.0 + 3.5 * 0.5);
  EXPECT_DOUBLE_EQ(wy, 3.0 + 7.5 * 0.5);
  int x, y;
  ASSERT_TRUE(map.worldToCell(wx, wy, &x, &y));
  EXPECT_EQ(x, 3);
  EXPECT_EQ(y, 7);
  EXPECT_FALSE(map.worldToCell(-2.1, 3.1, &x, &y));
}

// Each malformed input gives a MapLoadError naming the file and the problem.
struct BadYaml {
  const char* name;
  std::string yaml;
  const char* expected;
};

class MapIoRejects : public ::testing::TestWithParam<BadYaml> {};

TEST_P(MapIoRejects, WithAClearMessage) {
  TempDir dir;
  writeTestImage(dir.file("m.pgm"));
  write(dir.file("bad.yaml"), GetParam().yaml);
  try {
    loadMap(dir.file("bad.yaml"));
    FAIL() << "accepted " << GetParam().name;
  } catch (const MapLoadError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.yaml"), std::string::npos) << what;
    EXPECT_NE(what.find(GetParam().expected), std::string::npos) << what;
  }
}

INSTANTIATE_TEST_SUITE_P(
    MalformedYaml, MapIoRejects,
    ::testing::Values(
        BadYaml{"not yaml", "image: [unclosed\n", "not valid YAML"},
        BadYaml{"a scalar", "just text\n", "expected a YAML mapping"},
        BadYaml{"no image", "resolution: 0.1\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
                "missing key 'image'"},
        BadYaml{"no resolution", "image: m.pgm\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
                "missing key 'resolution'"},
        BadYaml{"zero resolution", "image: m.pgm\nresolution: 0\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
                "must be > 0"},
        BadYaml{"negative resolution", "image: m.pgm\nresolution: -0.05\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
                "must be > 0"},
        BadYaml{"text resolution", "image: m.pgm\nresolution: fine\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
                "must be a number"},
        BadYaml{"short origin", "image: m.pgm\nresolution: 0.1\norigin: [0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
                "[x, y, yaw]"},
        BadYaml{"nan origin", "image: m.pgm\nresolution: 0.1\norigin: [.nan,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
                "not finite"},
        BadYaml{"no negate", "image: m.pgm\nresolution: 0.1\norigin: [0,0,0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
                "missing key 'negate'"},
        BadYaml{"swapped thresholds", "image: m.pgm\nresolution: 0.1\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.1\nfree_thresh: 0.6\n",
                "thresholds"},
        BadYaml{"bad mode", "image: m.pgm\nresolution: 0.1\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\nmode: fancy\n",
                "unknown mode 'fancy'"},
        BadYaml{"missing image", "image: nothere.pgm\nresolution: 0.1\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
                "nothere.pgm' not found"}),
    [](const ::testing::TestParamInfo<BadYaml>& info) {
      std::string n = info.param.name;
      for (char& c : n) if (!isalnum(static_cast<unsigned char>(c))) c = '_';
      return n;
    });

TEST(MapIo, RejectsAMissingYaml) {
  EXPECT_THROW(loadMap("/nonexistent/map.yaml"), MapLoadError);
}

TEST(MapIo, RejectsAnImageThatIsNotAnImage) {
  TempDir dir;
  write(dir.file("m.pgm"), "this is not a picture");
  write(dir.file("m.yaml"), yamlFor("m.pgm"));
  try {
    loadMap(dir.file("m.yaml"));
    FAIL();
  } catch (const MapLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot be decoded"), std::string::npos) << e.what();
  }
}

TEST(MapIo, RejectsSixteenBitImages) {
  TempDir dir;
  cv::Mat img(2, 2, CV_16UC1, cv::Scalar(1000));
  ASSERT_TRUE(cv::imwrite(dir.file("m.png"), img));
  write(dir.file("m.yaml"), yamlFor("m.png"));
  try {
    loadMap(dir.file("m.yaml"));
    FAIL();
  } catch (const MapLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("16-bit"), std::string::npos) << e.what();
  }
}
