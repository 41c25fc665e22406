#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "bim_map_server/storey_set.h"

using namespace bim_map_server;
namespace fs = std::filesystem;

namespace {

struct Dir {
  Dir() {
    char tmpl[] = "/tmp/bim_storeys_XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~Dir() { fs::remove_all(path); }
  std::string file(const std::string& n) const { return path + "/" + n; }
  std::string path;
};

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

}  // namespace

TEST(StoreySet, ReadsTheIndexSortedByElevationWithPathsResolved) {
  Dir d;
  write(d.file("house.storeys.yaml"),
        "model: house\nstoreys:\n"
        "  - {name: \"Level 2\", id: Level_2, elevation: 3.1, map: house_Level_2.yaml}\n"
        "  - {name: Foundation, id: Foundation, elevation: -1.25, map: house_Foundation.yaml}\n"
        "  - {name: \"Level 1\", id: Level_1, elevation: 0.0, map: house_Level_1.yaml, semantics: house_Level_1.json}\n");
  const StoreySet set = loadStoreySet(d.file("house.storeys.yaml"));
  ASSERT_EQ(set.storeys.size(), 3u);
  EXPECT_EQ(set.model, "house");
  EXPECT_EQ(set.storeys[0].id, "Foundation");
  EXPECT_EQ(set.storeys[1].id, "Level_1");
  EXPECT_EQ(set.storeys[2].id, "Level_2");
  EXPECT_EQ(set.storeys[1].map_yaml, d.file("house_Level_1.yaml"));
  EXPECT_EQ(set.storeys[1].semantics_json, d.file("house_Level_1.json"));
  EXPECT_TRUE(set.storeys[0].semantics_json.empty());
  EXPECT_EQ(set.find("Level 2"), 2);
  EXPECT_EQ(set.find("Level_2"), 2);
  EXPECT_EQ(set.find("Attic"), -1);
  EXPECT_EQ(set.defaultStorey(), 1);  // the ground floor, not the foundation
}

TEST(StoreySet, RejectsAnIndexWithoutStoreys) {
  Dir d;
  write(d.file("x.storeys.yaml"), "model: x\nstoreys: []\n");
  EXPECT_THROW(loadStoreySet(d.file("x.storeys.yaml")), MapLoadError);
  EXPECT_THROW(loadStoreySet(d.file("missing.yaml")), MapLoadError);
}

TEST(StoreySet, RejectsANonFiniteElevationNamingTheStorey) {
  Dir d;
  for (const char* value : {".nan", ".inf", "-.inf"}) {
    write(d.file("x.storeys.yaml"), std::string("model: x\nstoreys:\n  - {name: Ground, id: G, elevation: 0.0, map: g.yaml}\n"
                                                "  - {name: Sky, id: Sky, elevation: ") + value + ", map: s.yaml}\n");
    try {
      loadStoreySet(d.file("x.storeys.yaml"));
      FAIL() << value;
    } catch (const MapLoadError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("x.storeys.yaml"), std::string::npos) << what;
      EXPECT_NE(what.find("storey 'Sky' has a non-finite elevation"), std::string::npos) << what;
    }
  }
}

TEST(StoreySet, RejectsAMalformedEntryNamingTheFile) {
  Dir d;
  write(d.file("x.storeys.yaml"), "storeys:\n  - {name: G, elevation: high, map: g.yaml}\n  - {name: H}\n");
  try {
    loadStoreySet(d.file("x.storeys.yaml"));
    FAIL();
  } catch (const MapLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("x.storeys.yaml': malformed storey entry"), std::string::npos) << e.what();
  }
}

TEST(StoreySet, SingleMapPicksUpTheSidecarBesideIt) {
  Dir d;
  write(d.file("m.yaml"), "image: m.pgm\n");
  write(d.file("m.json"), "{}");
  const StoreySet set = singleMapStoreySet(d.file("m.yaml"));
  ASSERT_EQ(set.storeys.size(), 1u);
  EXPECT_EQ(set.storeys[0].id, "m");
  EXPECT_EQ(set.storeys[0].semantics_json, d.file("m.json"));
}

TEST(StoreySemantics, ReadsSpacesDoorsAndWindows) {
  Dir d;
  write(d.file("s.json"), R"({"storey": {"name": "EG", "elevation": 0.5},
    "spaces": [{"guid": "a", "name": "1", "long_name": "Kitchen", "centroid": [1.5, 2.0],
                "polygon": [[0,0],[3,0],[3,4],[0,4]]},
               {"guid": "b", "name": "2", "long_name": null, "centroid": [5, 5], "polygon": []}],
    "doors": [{"guid": "d", "name": "Door 1", "centroid": [3, 2], "polygon": [[3,1.5],[3.2,1.5],[3.2,2.5]]}],
    "windows": []})");
  const StoreySemantics s = loadSemantics(d.file("s.json"));
  EXPECT_EQ(s.storey_name, "EG");
  EXPECT_DOUBLE_EQ(s.elevation, 0.5);
  ASSERT_EQ(s.spaces.size(), 2u);
  EXPECT_EQ(s.spaces[0].label(), "Kitchen");
  EXPECT_EQ(s.spaces[1].label(), "2");
  EXPECT_EQ(s.spaces[0].polygon.size(), 4u);
  EXPECT_DOUBLE_EQ(s.spaces[0].centroid[0], 1.5);
  ASSERT_EQ(s.doors.size(), 1u);
  EXPECT_EQ(s.doors[0].type, "IfcDoor");
  EXPECT_TRUE(s.windows.empty());
}

TEST(StoreySemantics, RejectsMalformedJsonNamingTheFile) {
  Dir d;
  write(d.file("bad.json"), "{\"spaces\": [");
  try {
    loadSemantics(d.file("bad.json"));
    FAIL();
  } catch (const MapLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos);
  }
}
