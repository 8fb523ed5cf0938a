// Ray casting of the simulated world with Embree (private to lhmap::sim): the static scene,
// the moving cars of one frame, and a thread pool over image rows.
#pragma once

#include <embree3/rtcore.h>

#include <memory>
#include <thread>
#include <vector>

#include "sim_world.h"

namespace lhmap::sim {

class EmbreeScene {
 public:
  EmbreeScene(RTCDevice device, const Mesh& mesh) : scene_(rtcNewScene(device)) {
    if (!mesh.triangles.empty()) {
      RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* vertices = static_cast<float*>(
          rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                  3 * sizeof(float), mesh.vertices.size()));
      for (size_t i = 0; i < mesh.vertices.size(); ++i) {
        for (int k = 0; k < 3; ++k) vertices[3 * i + k] = mesh.vertices[i][k];
      }
      auto* indices = static_cast<unsigned*>(
          rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                  3 * sizeof(unsigned), mesh.triangles.size()));
      for (size_t i = 0; i < mesh.triangles.size(); ++i) {
        for (int k = 0; k < 3; ++k)
          indices[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
      }
      rtcCommitGeometry(geometry);
      rtcAttachGeometry(scene_, geometry);
      rtcReleaseGeometry(geometry);
    }
    rtcCommitScene(scene_);
  }
  ~EmbreeScene() { rtcReleaseScene(scene_); }
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;
  RTCScene get() const { return scene_; }

 private:
  RTCScene scene_;
};

struct Hit {
  bool valid = false;
  float t = 0.0f;
  Eigen::Vector3f normal;  // unit, facing the ray
  uint32_t object = 0;
};

// The static world plus the moving cars of one frame.
struct FrameScene {
  const EmbreeScene* static_scene;
  const Mesh* static_mesh;
  std::unique_ptr<EmbreeScene> dynamic_scene;
  Mesh dynamic_mesh;

  Hit Intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tmax) const {
    Hit best;
    auto cast = [&](RTCScene scene, const Mesh& mesh, float far) {
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      RTCRayHit rh;
      rh.ray.org_x = origin.x();
      rh.ray.org_y = origin.y();
      rh.ray.org_z = origin.z();
      rh.ray.dir_x = dir.x();
      rh.ray.dir_y = dir.y();
      rh.ray.dir_z = dir.z();
      rh.ray.tnear = 0.0f;
      rh.ray.tfar = far;
      rh.ray.mask = 0xFFFFFFFF;
      rh.ray.flags = 0;
      rh.ray.time = 0.0f;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene, &context, &rh);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return;
      best.valid = true;
      best.t = rh.ray.tfar;
      Eigen::Vector3f n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
      n.normalize();
      if (n.dot(dir) > 0.0f) n = -n;
      best.normal = n;
      best.object = mesh.triangle_object[rh.hit.primID];
    };
    cast(static_scene->get(), *static_mesh, tmax);
    if (dynamic_scene) cast(dynamic_scene->get(), dynamic_mesh, best.valid ? best.t : tmax);
    return best;
  }

  bool Occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir) const {
    auto occluded = [&](RTCScene scene) {
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      RTCRay ray;
      ray.org_x = origin.x();
      ray.org_y = origin.y();
      ray.org_z = origin.z();
      ray.dir_x = dir.x();
      ray.dir_y = dir.y();
      ray.dir_z = dir.z();
      ray.tnear = 0.0f;
      ray.tfar = 1e4f;
      ray.mask = 0xFFFFFFFF;
      ray.flags = 0;
      ray.time = 0.0f;
      rtcOccluded1(scene, &context, &ray);
      return ray.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
    };
    return occluded(static_scene->get()) || (dynamic_scene && occluded(dynamic_scene->get()));
  }
};

// Runs f(row) for every row on `threads` threads, rows interleaved; results do not depend on the
// thread count.
template <typename F>
void ParallelRows(int rows, int threads, F&& f) {
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      for (int r = t; r < rows; r += threads) f(r);
    });
  }
  for (auto& th : pool) th.join();
}

}  // namespace lhmap::sim
