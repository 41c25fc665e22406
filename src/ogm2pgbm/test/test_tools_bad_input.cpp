// The command-line tools on bad input: exit code 2, one message naming the input and the problem, and no
// partial output (no pbstream, pgm or yaml of this run; an earlier output left as it was).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <utility>
#include <vector>

#include "bim_map_server/map_io.h"
#include "pbstream_test_util.h"
#include "ogm2pgbm/pbstream_writer.h"

namespace fs = std::filesystem;
using namespace ogm2pgbm;
using namespace ogm2pgbm::testing;

namespace {

struct ToolRun {
  int code = -1;
  std::string output;  // stdout and stderr
};

ToolRun runTool(const std::string& command) {
  ToolRun r;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return r;
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof(buf), pipe)) > 0;) r.output.append(buf, n);
  const int status = ::pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Names in a folder, sorted.
std::vector<std::string> listing(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

class ToolsBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = scratchDir() + "/" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::create_directories(dir_);
  }
  std::string dir_;
};

TEST_F(ToolsBadInput, Ogm2pgbmRejectsABadMapWithoutWritingAnything) {
  std::ofstream(dir_ + "/cut.pgm", std::ios::binary) << "P5\n60 40\n255\n" << std::string(1200, '\xfe');
  std::ofstream(dir_ + "/cut.yaml") << "image: cut.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                                       "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
  std::ofstream(dir_ + "/nokey.yaml") << "image: cut.pgm\norigin: [0, 0, 0]\nnegate: 0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"missing.yaml", "missing.yaml': file not found"},
      {"nokey.yaml", "nokey.yaml': missing key 'resolution'"},
      {"cut.yaml", "cut.pgm' is truncated or inconsistent"}};
  for (const auto& [yaml, expected] : cases) {
    const ToolRun r = runTool(std::string(OGM2PGBM_EXE) + " " + dir_ + "/" + yaml + " -o " + dir_ + "/out.pbstream --bag " +
                      dir_ + "/out.bag --quiet");
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(expected), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  EXPECT_EQ(listing(dir_), (std::vector<std::string>{"cut.pgm", "cut.yaml", "nokey.yaml"}));
}

TEST_F(ToolsBadInput, Ogm2pgbmRejectsAnUnknownGridModelOrNodeStampsNamingThem) {
  const std::string map = std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml";
  for (const auto& [option, expected] : std::vector<std::pair<std::string, std::string>>{
           {"--grid-model slam", "--grid-model must be known or insertion, got 'slam'"},
           {"--node-stamps unix", "--node-stamps must be epoch or path"}}) {
    const ToolRun r = runTool(std::string(OGM2PGBM_EXE) + " " + map + " -o " + dir_ + "/out.pbstream " + option);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(expected), std::string::npos) << r.output;
  }
  EXPECT_TRUE(listing(dir_).empty());
}

TEST_F(ToolsBadInput, Ogm2pgbmKeepsAnEarlierMapWhenItsOutputCannotBeWritten) {
  // The preview's folder does not exist: the run fails after the map was built. The earlier pbstream was deleted
  // with the new one; now nothing of this run is written and the earlier file stays byte for byte.
  const std::string map = std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml";
  const std::string earlier = "an earlier map";
  std::ofstream(dir_ + "/out.pbstream") << earlier;
  const ToolRun r = runTool(std::string(OGM2PGBM_EXE) + " " + map + " -o " + dir_ + "/out.pbstream --bag " + dir_ +
                    "/out.bag --preview " + dir_ + "/no/such/folder/p.png --quiet");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("cannot write '" + dir_ + "/no/such/folder/p.png'"), std::string::npos) << r.output;
  EXPECT_EQ(listing(dir_), (std::vector<std::string>{"out.pbstream"}));
  EXPECT_EQ(readFile(dir_ + "/out.pbstream"), earlier);
}

TEST_F(ToolsBadInput, PbstreamToolsRejectBadFilesWithoutWritingAMap) {
  const std::string valid = dir_ + "/valid.pbstream";
  writePbstream(smallMap(), valid);
  const std::string bytes = readFile(valid);
  writeFile(dir_ + "/garbage.pbstream", "not a pbstream at all");
  writeFile(dir_ + "/cut.pbstream", bytes.substr(0, bytes.size() / 2));
  // Rewired so that node (0, 2)'s record names node (0, 9): the pose graph has no pose for it.
  RawFile raw = splitRecords(bytes);
  std::vector<std::string> records;
  for (const RawRecord& rec : raw.records) records.push_back(rec.compressed);
  records[7] = gzipBytes(gunzipBytes(records[7]) + std::string("\x22\x04\x0a\x02\x10\x09", 6));
  writeFile(dir_ + "/no_pose.pbstream", joinRecords(records));
  fs::remove(valid);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"missing.pbstream", "missing.pbstream': file not found"},
      {"garbage.pbstream", "garbage.pbstream': wrong magic number"},
      {"cut.pbstream", "cut.pbstream': record"},
      {"no_pose.pbstream", "node has no pose in the pose graph (1): node (0, 9)"}};
  for (const auto& [file, expected] : cases) {
    const ToolRun to_ogm = runTool(std::string(PBSTREAM_TO_OGM_EXE) + " " + dir_ + "/" + file + " --out " + dir_ + "/map");
    EXPECT_EQ(to_ogm.code, 2) << to_ogm.output;
    EXPECT_NE(to_ogm.output.find(expected), std::string::npos) << to_ogm.output;
    // pbstream_info: 2 when the file cannot be read, 1 when it reads but fails validation (the report says why).
    const ToolRun info = runTool(std::string(PBSTREAM_INFO_EXE) + " " + dir_ + "/" + file);
    EXPECT_EQ(info.code, file == "no_pose.pbstream" ? 1 : 2) << info.output;
    EXPECT_NE(info.output.find(expected), std::string::npos) << info.output;
  }
  EXPECT_EQ(listing(dir_), (std::vector<std::string>{"cut.pbstream", "garbage.pbstream", "no_pose.pbstream"}));
}

}  // namespace
