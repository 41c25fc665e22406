#include "ogm2pgbm/mesh_world.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

namespace ogm2pgbm {

// Embree works in single precision: the vertices are stored relative to the mesh's centre, so a building
// far from its coordinate origin (site coordinates) keeps sub-millimetre precision.
struct MeshWorld::Scene {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  double origin[3] = {0.0, 0.0, 0.0};
  std::vector<float> normals;  // unit geometric normal per triangle (x, y, z)

  ~Scene() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

MeshWorld::MeshWorld(std::vector<double> vertices, std::vector<uint32_t> triangles, std::vector<Surface> surfaces)
    : scene_(std::make_unique<Scene>()), surfaces_(std::move(surfaces)) {
  if (vertices.size() % 3 != 0) throw std::invalid_argument("the vertex array's size is not a multiple of 3");
  if (triangles.size() % 3 != 0) throw std::invalid_argument("the triangle array's size is not a multiple of 3");
  const size_t nv = vertices.size() / 3, nt = triangles.size() / 3;
  if (surfaces_.size() != nt)
    throw std::invalid_argument("one surface kind per triangle expected (" + std::to_string(nt) + " triangles, " +
                                std::to_string(surfaces_.size()) + " surface kinds)");
  for (double v : vertices)
    if (!std::isfinite(v)) throw std::invalid_argument("a vertex coordinate is not finite");
  for (uint32_t i : triangles)
    if (i >= nv) throw std::invalid_argument("a triangle refers to vertex " + std::to_string(i) + " of " + std::to_string(nv));
  for (Surface s : surfaces_)
    if (s != Surface::kOpaque && s != Surface::kGlass)
      throw std::invalid_argument("unknown surface kind " + std::to_string(static_cast<int>(s)));

  double lo[3] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
  double hi[3] = {-lo[0], -lo[1], -lo[2]};
  for (size_t i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], vertices[3 * i + k]);
      hi[k] = std::max(hi[k], vertices[3 * i + k]);
    }
  if (nv > 0) {
    for (int k = 0; k < 3; ++k) scene_->origin[k] = 0.5 * (lo[k] + hi[k]);
    z_min_ = lo[2];
    z_max_ = hi[2];
  }

  Scene& s = *scene_;
  s.device = rtcNewDevice("threads=1");
  if (!s.device) throw std::runtime_error("Embree: cannot create a device");
  s.scene = rtcNewScene(s.device);
  rtcSetSceneBuildQuality(s.scene, RTC_BUILD_QUALITY_HIGH);
  s.normals.assign(3 * nt, 0.0f);
  if (nt > 0) {
    RTCGeometry geom = rtcNewGeometry(s.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
    auto* ib = static_cast<uint32_t*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), nt));
    if (!vb || !ib) {
      rtcReleaseGeometry(geom);
      throw std::runtime_error("Embree: cannot allocate the mesh buffers");
    }
    for (size_t i = 0; i < nv; ++i)
      for (int k = 0; k < 3; ++k) vb[3 * i + k] = static_cast<float>(vertices[3 * i + k] - s.origin[k]);
    std::memcpy(ib, triangles.data(), triangles.size() * sizeof(uint32_t));
    for (size_t t = 0; t < nt; ++t) {
      const double* a = &vertices[3 * triangles[3 * t]];
      const double* b = &vertices[3 * triangles[3 * t + 1]];
      const double* c = &vertices[3 * triangles[3 * t + 2]];
      const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      const double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
      const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (len > 0.0)
        for (int k = 0; k < 3; ++k) s.normals[3 * t + k] = static_cast<float>(n[k] / len);
    }
    rtcCommitGeometry(geom);
    rtcAttachGeometry(s.scene, geom);
    rtcReleaseGeometry(geom);
  }
  rtcCommitScene(s.scene);
}

MeshWorld::~MeshWorld() = default;
MeshWorld::MeshWorld(MeshWorld&&) noexcept = default;
MeshWorld& MeshWorld::operator=(MeshWorld&&) noexcept = default;

size_t MeshWorld::count(Surface kind) const { return static_cast<size_t>(std::count(surfaces_.begin(), surfaces_.end(), kind)); }

MeshHit MeshWorld::cast(const double origin[3], const double direction[3], double t_near, double t_far) const {
  MeshHit out;
  if (surfaces_.empty() || !(t_far > t_near)) return out;
  const Scene& s = *scene_;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(origin[0] - s.origin[0]);
  rh.ray.org_y = static_cast<float>(origin[1] - s.origin[1]);
  rh.ray.org_z = static_cast<float>(origin[2] - s.origin[2]);
  rh.ray.dir_x = static_cast<float>(direction[0]);
  rh.ray.dir_y = static_cast<float>(direction[1]);
  rh.ray.dir_z = static_cast<float>(direction[2]);
  rh.ray.tnear = static_cast<float>(std::max(0.0, t_near));
  rh.ray.tfar = std::isfinite(t_far) ? static_cast<float>(t_far) : std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.flags = 0;
  rh.ray.time = 0.0f;
  rh.ray.id = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(s.scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
  out.hit = true;
  out.range = rh.ray.tfar;
  const size_t t = rh.hit.primID;
  const double dn = std::sqrt(direction[0] * direction[0] + direction[1] * direction[1] + direction[2] * direction[2]);
  const double c = (s.normals[3 * t] * direction[0] + s.normals[3 * t + 1] * direction[1] + s.normals[3 * t + 2] * direction[2]) /
                   std::max(dn, 1e-300);
  out.cos_incidence = std::min(1.0, std::abs(c));
  out.surface = surfaces_[t];
  return out;
}

namespace {

[[noreturn]] void bad(const std::string& path, const std::string& why) {
  throw MeshLoadError(path + ": " + why);
}

size_t typeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

double readScalar(const char* p, const std::string& t) {
  if (t == "char" || t == "int8") return static_cast<double>(*reinterpret_cast<const int8_t*>(p));
  if (t == "uchar" || t == "uint8") return static_cast<double>(*reinterpret_cast<const uint8_t*>(p));
  int16_t i16;
  uint16_t u16;
  int32_t i32;
  uint32_t u32;
  float f;
  double d;
  if (t == "short" || t == "int16") return std::memcpy(&i16, p, 2), i16;
  if (t == "ushort" || t == "uint16") return std::memcpy(&u16, p, 2), u16;
  if (t == "int" || t == "int32") return std::memcpy(&i32, p, 4), i32;
  if (t == "uint" || t == "uint32") return std::memcpy(&u32, p, 4), u32;
  if (t == "float" || t == "float32") return std::memcpy(&f, p, 4), f;
  return std::memcpy(&d, p, 8), d;
}

struct Property {
  std::string name, type;
  bool list = false;
  std::string count_type;
};

struct Element {
  std::string name;
  size_t count = 0;
  std::vector<Property> properties;
};

}  // namespace

MeshWorld MeshWorld::loadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) bad(path, "cannot open the mesh file");
  std::string line;
  if (!std::getline(in, line) || line.substr(0, 3) != "ply") bad(path, "not a PLY file (no 'ply' magic line)");
  std::vector<Element> elements;
  bool binary_le = false, ended = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string word;
    ss >> word;
    if (word == "format") {
      std::string fmt;
      ss >> fmt;
      if (fmt != "binary_little_endian") bad(path, "PLY format '" + fmt + "' is not supported (binary_little_endian expected)");
      binary_le = true;
    } else if (word == "element") {
      Element e;
      long long n = -1;
      ss >> e.name >> n;
      if (n < 0) bad(path, "element '" + e.name + "' has no valid count");
      e.count = static_cast<size_t>(n);
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) bad(path, "a property before any element");
      Property p;
      std::string t;
      ss >> t;
      if (t == "list") {
        p.list = true;
        ss >> p.count_type >> p.type >> p.name;
        if (!typeSize(p.count_type) || !typeSize(p.type)) bad(path, "list property '" + p.name + "' has an unknown type");
      } else {
        p.type = t;
        ss >> p.name;
        if (!typeSize(p.type)) bad(path, "property '" + p.name + "' has unknown type '" + t + "'");
      }
      elements.back().properties.push_back(p);
    } else if (word == "end_header") {
      ended = true;
      break;
    } else if (word != "comment" && word != "obj_info" && !word.empty()) {
      bad(path, "unexpected header line '" + line + "'");
    }
  }
  if (!ended) bad(path, "the PLY header has no end_header");
  if (!binary_le) bad(path, "the PLY header has no 'format binary_little_endian 1.0' line");

  std::vector<double> vertices;
  std::vector<uint32_t> triangles;
  std::vector<Surface> surfaces;
  bool have_vertices = false, have_faces = false;
  for (const Element& e : elements) {
    if (e.name == "vertex") {
      int ix = -1, iy = -1, iz = -1;
      size_t stride = 0;
      std::vector<size_t> offset;
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const Property& p = e.properties[k];
        if (p.list) bad(path, "vertex property '" + p.name + "' is a list");
        offset.push_back(stride);
        stride += typeSize(p.type);
        if (p.name == "x") ix = static_cast<int>(k);
        if (p.name == "y") iy = static_cast<int>(k);
        if (p.name == "z") iz = static_cast<int>(k);
      }
      if (ix < 0 || iy < 0 || iz < 0) bad(path, "the vertex element lacks x, y or z");
      std::vector<char> buf(stride * e.count);
      if (!in.read(buf.data(), static_cast<std::streamsize>(buf.size())))
        bad(path, "truncated: " + std::to_string(e.count) + " vertices announced, the file ends before");
      vertices.resize(3 * e.count);
      for (size_t i = 0; i < e.count; ++i) {
        const char* row = buf.data() + i * stride;
        vertices[3 * i] = readScalar(row + offset[ix], e.properties[ix].type);
        vertices[3 * i + 1] = readScalar(row + offset[iy], e.properties[iy].type);
        vertices[3 * i + 2] = readScalar(row + offset[iz], e.properties[iz].type);
      }
      have_vertices = true;
    } else if (e.name == "face") {
      triangles.reserve(3 * e.count);
      surfaces.reserve(e.count);
      for (size_t i = 0; i < e.count; ++i) {
        Surface surface = Surface::kOpaque;
        bool got_indices = false;
        for (const Property& p : e.properties) {
          char tmp[8];
          if (p.list) {
            const size_t cs = typeSize(p.count_type), is = typeSize(p.type);
            if (!in.read(tmp, static_cast<std::streamsize>(cs))) bad(path, "truncated in face " + std::to_string(i));
            const double n = readScalar(tmp, p.count_type);
            if (p.name != "vertex_indices" && p.name != "vertex_index") {
              in.ignore(static_cast<std::streamsize>(n * is));
              continue;
            }
            if (n != 3) bad(path, "face " + std::to_string(i) + " has " + std::to_string(static_cast<long>(n)) +
                                      " vertices: only triangles are supported");
            for (int k = 0; k < 3; ++k) {
              if (!in.read(tmp, static_cast<std::streamsize>(is))) bad(path, "truncated in face " + std::to_string(i));
              const double v = readScalar(tmp, p.type);
              if (v < 0) bad(path, "face " + std::to_string(i) + " has a negative vertex index");
              triangles.push_back(static_cast<uint32_t>(v));
            }
            got_indices = true;
          } else {
            const size_t sz = typeSize(p.type);
            if (!in.read(tmp, static_cast<std::streamsize>(sz))) bad(path, "truncated in face " + std::to_string(i));
            if (p.name == "surface") {
              const double v = readScalar(tmp, p.type);
              if (v != 0 && v != 1) bad(path, "face " + std::to_string(i) + " has unknown surface kind " + std::to_string(v));
              surface = static_cast<Surface>(static_cast<uint8_t>(v));
            }
          }
        }
        if (!got_indices) bad(path, "the face element has no vertex_indices list");
        surfaces.push_back(surface);
      }
      have_faces = true;
    } else {
      size_t stride = 0;
      for (const Property& p : e.properties) {
        if (p.list) bad(path, "element '" + e.name + "' with list properties is not supported");
        stride += typeSize(p.type);
      }
      in.ignore(static_cast<std::streamsize>(stride * e.count));
    }
  }
  if (!have_vertices || !have_faces) bad(path, "the PLY file needs a vertex and a face element");
  try {
    return MeshWorld(std::move(vertices), std::move(triangles), std::move(surfaces));
  } catch (const std::invalid_argument& e) {
    bad(path, e.what());
  }
}

}  // namespace ogm2pgbm
