#include <gtest/gtest.h>
#include <sys/resource.h>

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

// --- Bad input (issue 8): every case a MapLoadError naming the yaml and the problem, nothing else. ---

namespace {

// The message of the MapLoadError that loading `yaml` throws ("" when it loads).
std::string loadError(const std::string& yaml) {
  try {
    loadMap(yaml);
  } catch (const MapLoadError& e) {
    return e.what();
  }
  return "";
}

// PNG's chunk CRC (ISO 3309), so a crafted chunk passes libpng's check and reaches the size check.
uint32_t pngCrc(const std::string& bytes) {
  uint32_t c = 0xffffffffu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}

long peakRssKiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

}  // namespace

TEST(MapIoBadInput, RejectsEachMissingRequiredKey) {
  TempDir dir;
  writeTestImage(dir.file("m.pgm"));
  const std::vector<std::pair<std::string, std::string>> keys = {
      {"image", "m.pgm"}, {"resolution", "0.1"}, {"origin", "[0, 0, 0]"},
      {"negate", "0"},    {"occupied_thresh", "0.65"}, {"free_thresh", "0.196"}};
  for (const auto& missing : keys) {
    std::string text;
    for (const auto& [key, value] : keys)
      if (key != missing.first) text += key + ": " + value + "\n";
    write(dir.file("bad.yaml"), text);
    const std::string what = loadError(dir.file("bad.yaml"));
    EXPECT_NE(what.find("bad.yaml"), std::string::npos) << missing.first << ": " << what;
    EXPECT_NE(what.find("missing key '" + missing.first + "'"), std::string::npos) << what;
  }
  write(dir.file("bad.yaml"), "");
  EXPECT_NE(loadError(dir.file("bad.yaml")).find("expected a YAML mapping"), std::string::npos);
}

TEST(MapIoBadInput, RejectsAnImageThatIsAFolder) {
  TempDir dir;
  fs::create_directory(dir.file("m.pgm"));
  write(dir.file("m.yaml"), yamlFor("m.pgm"));
  EXPECT_NE(loadError(dir.file("m.yaml")).find("m.pgm' not found"), std::string::npos);
}

TEST(MapIoBadInput, RejectsFloatImagesNamingTheDepth) {
  TempDir dir;
  ASSERT_TRUE(cv::imwrite(dir.file("m.tiff"), cv::Mat(2, 2, CV_32FC1, cv::Scalar(0.5))));
  write(dir.file("m.yaml"), yamlFor("m.tiff"));
  const std::string what = loadError(dir.file("m.yaml"));
  EXPECT_NE(what.find("m.yaml"), std::string::npos) << what;
  EXPECT_NE(what.find("32-bit samples; map_server maps are 8-bit"), std::string::npos) << what;
}

TEST(MapIoBadInput, ReadsTheImageFormatFromItsContentNotItsName) {
  // A PNG saved as .pgm is still an 8-bit grey image: map_server (SDL_image) loads it, so do we.
  TempDir dir;
  writeTestImage(dir.file("real.png"));
  fs::rename(dir.file("real.png"), dir.file("m.pgm"));
  write(dir.file("m.yaml"), yamlFor("m.pgm"));
  EXPECT_EQ(loadMap(dir.file("m.yaml")).width, 3);
  // 16-bit PGM (maxval 65535): the depth is named, as for 16-bit PNGs.
  std::ofstream(dir.file("deep.pgm"), std::ios::binary) << "P5\n3 2\n65535\n" << std::string(12, '\x80');
  write(dir.file("deep.yaml"), yamlFor("deep.pgm"));
  EXPECT_NE(loadError(dir.file("deep.yaml")).find("16-bit"), std::string::npos);
}

TEST(MapIoBadInput, RejectsAPgmWhoseHeaderDeclaresMoreThanItHolds) {
  TempDir dir;
  // Truncated: 60 x 40 declared, half the pixels present.
  std::ofstream(dir.file("cut.pgm"), std::ios::binary) << "P5\n# a comment\n60 40\n255\n" << std::string(1200, '\xfe');
  write(dir.file("cut.yaml"), yamlFor("cut.pgm"));
  std::string what = loadError(dir.file("cut.yaml"));
  EXPECT_NE(what.find("cut.yaml"), std::string::npos) << what;
  EXPECT_NE(what.find("is truncated or inconsistent: its header declares 60 x 40 pixels (2400 bytes) but the file "
                      "holds 1200 bytes"), std::string::npos) << what;
  // Absurd: 100000 x 100000 declared in a 100-byte file. OpenCV threw past its pixel limit (not a MapLoadError:
  // it took the map server's manager down); nothing of that size may be allocated.
  std::ofstream(dir.file("huge.pgm"), std::ios::binary) << "P5\n100000 100000\n255\n" << std::string(100, '\0');
  write(dir.file("huge.yaml"), yamlFor("huge.pgm"));
  const long before = peakRssKiB();
  what = loadError(dir.file("huge.yaml"));
  EXPECT_NE(what.find("declares 100000 x 100000 pixels (10000000000 bytes) but the file holds 100 bytes"),
            std::string::npos) << what;
  EXPECT_LT(peakRssKiB() - before, 64 * 1024) << "KiB of peak RSS more";
  // Colour (P6) counts three bytes a pixel.
  std::ofstream(dir.file("rgb.ppm"), std::ios::binary) << "P6\n2 2\n255\n" << std::string(6, '\xfe');
  write(dir.file("rgb.yaml"), yamlFor("rgb.ppm"));
  EXPECT_NE(loadError(dir.file("rgb.yaml")).find("(12 bytes) but the file holds 6"), std::string::npos);
  std::ofstream(dir.file("zero.pgm"), std::ios::binary) << "P5\n0 5\n255\n";
  write(dir.file("zero.yaml"), yamlFor("zero.pgm"));
  EXPECT_NE(loadError(dir.file("zero.yaml")).find("declares 0 x 5 pixels"), std::string::npos);
}

TEST(MapIoBadInput, RejectsAPngDeclaringMorePixelsThanOpenCvAllows) {
  // An IHDR of 100000 x 100000 with no image data: cv::imread threw cv::Exception (an abort in the nodelet).
  TempDir dir;
  std::string png = "\x89PNG\r\n\x1a\n";
  auto be32 = [](uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
                       static_cast<char>(v)};
  };
  const std::string ihdr = "IHDR" + be32(100000) + be32(100000) + std::string("\x08\x00\x00\x00\x00", 5);
  png += be32(13) + ihdr + be32(pngCrc(ihdr));
  // An empty IDAT: libpng reads the header up to the first IDAT, then OpenCV checks the size.
  png += be32(0) + "IDAT" + be32(pngCrc("IDAT")) + be32(0) + "IEND" + be32(pngCrc("IEND"));
  std::ofstream(dir.file("huge.png"), std::ios::binary) << png;
  write(dir.file("m.yaml"), yamlFor("huge.png"));
  const std::string what = loadError(dir.file("m.yaml"));
  EXPECT_NE(what.find("m.yaml"), std::string::npos) << what;
  EXPECT_NE(what.find("huge.png' is truncated or inconsistent: its header declares 100000 x 100000 pixels"),
            std::string::npos) << what;
}

namespace {

std::string be32(uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8), static_cast<char>(v)};
}
std::string le32(uint32_t v) {
  return {static_cast<char>(v), static_cast<char>(v >> 8), static_cast<char>(v >> 16), static_cast<char>(v >> 24)};
}
std::string le16(uint16_t v) { return {static_cast<char>(v), static_cast<char>(v >> 8)}; }

// A grey 8-bit PNG declaring width x height, with `idat` as its (unchecked) image data.
std::string pngDeclaring(uint32_t width, uint32_t height, const std::string& idat) {
  const std::string ihdr = "IHDR" + be32(width) + be32(height) + std::string("\x08\x00\x00\x00\x00", 5);
  return "\x89PNG\r\n\x1a\n" + be32(13) + ihdr + be32(pngCrc(ihdr)) + be32(idat.size()) + "IDAT" + idat +
         be32(pngCrc("IDAT" + idat)) + be32(0) + "IEND" + be32(pngCrc("IEND"));
}

// A 24-bit BMP declaring width x height with `compression`, and `data` as its pixels.
std::string bmpDeclaring(int32_t width, int32_t height, uint32_t compression, const std::string& data) {
  return "BM" + le32(54 + data.size()) + le32(0) + le32(54) + le32(40) + le32(width) + le32(height) + le16(1) +
         le16(24) + le32(compression) + le32(data.size()) + le32(2835) + le32(2835) + le32(0) + le32(0) + data;
}

// Loads `image` (bytes) as a map and returns the error; the peak RSS may grow by 64 MiB at most.
std::string loadErrorOfImage(const std::string& image) {
  TempDir dir;
  std::ofstream(dir.file("m.img"), std::ios::binary) << image;
  write(dir.file("m.yaml"), yamlFor("m.img"));
  const long before = peakRssKiB();
  const std::string what = loadError(dir.file("m.yaml"));
  EXPECT_LT(peakRssKiB() - before, 64 * 1024) << "KiB of peak RSS more for: " << what;
  EXPECT_NE(what.find("m.yaml"), std::string::npos) << what;
  return what;
}

}  // namespace

// Found by fuzz_map_loader: a tiny compressed or ASCII image declaring 30000 x 30000 pixels made OpenCV
// allocate 900 MB before it found the data missing (below its 2^30-pixel limit, so no exception either).
TEST(MapIoBadInput, RejectsADeclaredSizeTheFileCannotHoldWithoutAllocating) {
  std::string what = loadErrorOfImage(pngDeclaring(30000, 30000, std::string(100, '\0')));
  EXPECT_NE(what.find("is truncated or inconsistent: its header declares 30000 x 30000 pixels (900030000 bytes) but "
                      "the file holds 124 bytes of pixel data (a png holds at most 1032 times that)"),
            std::string::npos) << what;
  what = loadErrorOfImage("P2\n30000 30000\n255\n0 0 0\n");  // ASCII: a digit and a separator a pixel
  EXPECT_NE(what.find("declares 30000 x 30000 pixels (1799999999 bytes) but the file holds 6 bytes"), std::string::npos)
      << what;
  what = loadErrorOfImage("P4\n30000 30000\n" + std::string(100, '\0'));  // bitmap: 8 pixels a byte
  EXPECT_NE(what.find("(112500000 bytes) but the file holds 100 bytes"), std::string::npos) << what;
  what = loadErrorOfImage(bmpDeclaring(30000, -30000, 0, std::string(100, '\0')));  // top-down
  EXPECT_NE(what.find("declares 30000 x 30000 pixels (2700000000 bytes) but the file holds 100 bytes"),
            std::string::npos) << what;
  // A JPEG frame header declaring 60000 x 60000 grey pixels in a few bytes.
  what = loadErrorOfImage(std::string("\xff\xd8\xff\xe0\x00\x04\x00\x00\xff\xc0\x00\x0b\x08\xea\x60\xea\x60\x01\x01\x11\x00", 21) +
                          std::string(100, '\0'));
  EXPECT_NE(what.find("declares 60000 x 60000 pixels (3600000000 bytes) but the file holds 113 bytes of pixel data "
                      "(a jpeg holds at most 512 times that)"), std::string::npos) << what;
  // A little-endian TIFF directory: 40000 x 40000, 8 bits, 1 sample, uncompressed.
  std::string tiff = std::string("II*\0", 4) + le32(8) + le16(4);
  for (const auto& [tag, value] : {std::pair<uint16_t, uint32_t>{256, 40000}, {257, 40000}, {258, 8}, {277, 1}})
    tiff += le16(tag) + le16(4) + le32(1) + le32(value);
  what = loadErrorOfImage(tiff + le32(0) + std::string(100, '\0'));
  EXPECT_NE(what.find("declares 40000 x 40000 pixels (1600000000 bytes) but the file holds 162 bytes"),
            std::string::npos) << what;
}

TEST(MapIoBadInput, RejectsAMapOfMoreThanTheCellLimit) {
  // 20000 x 10000 cells with enough (unchecked) data to hold them compressed: over kMaxMapCells all the same.
  const std::string what = loadErrorOfImage(pngDeclaring(20000, 10000, std::string(200 * 1024, '\0')));
  EXPECT_NE(what.find("is too large: its header declares 20000 x 10000 pixels (200010000 bytes), more than the "
                      "100000000 cells a map may have"), std::string::npos) << what;
}

TEST(MapIoBadInput, RejectsImageFormatsItDoesNotCheck) {
  // An RLE bitmap can skip 255 x 255 pixels in 4 bytes: its declared size says nothing about the file.
  std::string what = loadErrorOfImage(bmpDeclaring(4, 4, 1, std::string("\x00\x01", 2)));
  EXPECT_NE(what.find("cannot be decoded: it is a compressed bmp"), std::string::npos) << what;
  what = loadErrorOfImage("RIFF\x10\0\0\0WEBPVP8 ");
  EXPECT_NE(what.find("cannot be decoded: it is not a pgm/ppm/pbm, png, bmp, jpeg or tiff image"), std::string::npos)
      << what;
  what = loadErrorOfImage("P5 12 1");  // no maxval
  EXPECT_NE(what.find("malformed netpbm header"), std::string::npos) << what;
}

TEST(MapIoBadInput, StillLoadsUncompressedBmpAndTiffMaps) {
  TempDir dir;
  for (const char* name : {"m.bmp", "m.tiff"}) {
    writeTestImage(dir.file(name));
    write(dir.file("m.yaml"), yamlFor(name));
    const OccupancyMap map = loadMap(dir.file("m.yaml"));
    EXPECT_EQ(map.width, 3) << name;
    EXPECT_EQ(map.at(1, 1), kOccupied) << name;
  }
}

TEST(MapIoBadInput, LoadsFromPathsThatAreNotUtf8) {
  // POSIX paths are bytes: a folder and an image named in Latin-1 (0xE9, e acute) load as any other, and a
  // missing one is named byte for byte.
  TempDir dir;
  const std::string folder = dir.file("caf\xe9");
  fs::create_directory(folder);
  writeTestImage(folder + "/carte\xe9.pgm");
  write(folder + "/carte\xe9.yaml", yamlFor("carte\xe9.pgm"));
  const OccupancyMap map = loadMap(folder + "/carte\xe9.yaml");
  EXPECT_EQ(map.width, 3);
  EXPECT_EQ(map.at(1, 1), kOccupied);
  write(folder + "/other.yaml", yamlFor("absent\xe9.pgm"));
  const std::string what = loadError(folder + "/other.yaml");
  EXPECT_NE(what.find("caf\xe9/other.yaml"), std::string::npos) << what;
  EXPECT_NE(what.find("absent\xe9.pgm' not found"), std::string::npos) << what;
  // Saving there works too, through the temporary files.
  saveMap(map, folder + "/copie\xe9");
  EXPECT_EQ(loadMap(folder + "/copie\xe9.yaml").data, map.data);
}

TEST(MapIoBadInput, AFailedSaveLeavesNoFileBehind) {
  TempDir dir;
  const OccupancyMap map(4, 3, 0.05, 0.0, 0.0, kFree);
  EXPECT_THROW(saveMap(map, dir.file("no/such/folder/m")), MapLoadError);
  EXPECT_THROW(saveMap(OccupancyMap(), dir.file("empty")), MapLoadError);
  EXPECT_EQ(dir.entries(), 0u);
}
