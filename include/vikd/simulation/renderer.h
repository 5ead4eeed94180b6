// Rendered camera images of the simulated scene (docs/simulator.md "Rendered images"): every
// pixel's ray, through the calibrated pinhole-radtan model, is cast against the scene's surfaces
// (the terrain height field, the room's walls, ceiling and pillars, the mine's tunnel walls and
// ceiling)
// and shaded with a procedural texture of the surface coordinates, so the image front-end runs on
// real pixels whose geometry is known exactly (SceneRenderer::CastRay gives the truth).
//
// The texture is smooth value noise plus sharp-edged painted rectangles (the corners the
// detector finds), with octaves and edges faded by the pixel's footprint on the surface so
// distant surfaces do not alias. Exposure changes slowly over time; near the mine's blackouts the
// image darkens, and inside them only a trace of the scene is left above the sensor noise.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/simulation/scene.h"
#include "vikd/vision/camera_model.h"

namespace vikd {
namespace sim {

struct SimulatorOptions;
struct SimulationResult;

struct RenderOptions {
  /// Multiplies every texture wavelength and the painted rectangles' cell size.
  double texture_scale = 1.0;
  /// Relative amplitude of the slow exposure change (two sines) and its main period [s].
  double exposure_variation = 0.15;
  double exposure_period_s = 7.0;
  /// Brightness inside a blackout relative to a normal frame; near them it falls to
  /// BlackoutFade's 0.25 (the same fade the simulated feature tracks follow).
  double blackout_brightness = 0.03;
  /// Gaussian sensor noise σ [grey levels of 255].
  double image_noise = 1.0;
  /// Mine headlamp: brightness falls as 1 / (1 + (range / this)²); 0 turns the falloff off. The
  /// lab room is lit evenly.
  double headlamp_range_m = 7.0;
  /// Rays longer than this see nothing (black) [m].
  double max_range_m = 60.0;
  /// Worker threads for the rows of an image (0: std::thread::hardware_concurrency).
  int threads = 0;
  bool IsValid(std::string* why) const;
};

/// Where a ray meets the scene.
struct RayHit {
  double range = 0.0;  // along the unit ray [m]
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_W = Eigen::Vector3d::UnitZ();        // unit surface normal, facing the ray
  Eigen::Vector2d texture_uv = Eigen::Vector2d::Zero();  // surface coordinates [m]
  int surface = 0;  // 0 floor, 1 ceiling, 2.. walls (room: 4; mine: 4 per segment), pillars
};

/// RayHit::surface of the room's first pillar (scene.h Pillar); pillar i is this + i.
constexpr int kFirstPillarSurface = 6;

class SceneRenderer {
 public:
  /// `seed` decorrelates the textures of different sequences. CHECK-fails on invalid options.
  SceneRenderer(const Scene& scene, const PinholeRadtanCamera& camera, uint32_t seed,
                const RenderOptions& options = {});
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  /// The 8-bit grey image of the camera at T_W_C. `brightness` scales the exposure (1: a normal
  /// frame); `frame_index` seeds the sensor noise (the same arguments give the same image).
  cv::Mat Render(const Eigen::Isometry3d& T_W_C, double brightness, uint64_t frame_index) const;

  /// The first surface along the ray from o_W in unit direction d_W; false when none is within
  /// max_range_m.
  bool CastRay(const Eigen::Vector3d& o_W, const Eigen::Vector3d& d_W, RayHit* hit) const;
  /// The surface point seen at distorted pixel `uv` from T_W_C (false: no surface, or the pixel
  /// does not unproject).
  bool SurfacePoint(const Eigen::Isometry3d& T_W_C, const Eigen::Vector2d& uv,
                    Eigen::Vector3d* p_W) const;

  const PinholeRadtanCamera& camera() const { return camera_; }

 private:
  struct Geometry;
  /// What every ray from one camera position shares: the position, the tunnel segments near it
  /// (mine) and the ceiling above it.
  struct RayOrigin {
    Eigen::Vector3d o_W = Eigen::Vector3d::Zero();
    std::vector<int> candidates;
    double camera_ceiling = 0.0;
  };
  RayOrigin Origin(const Eigen::Vector3d& o_W) const;
  bool CastRayFrom(const RayOrigin& origin, const Eigen::Vector3d& d_W, RayHit* hit) const;
  /// Grey level in [0, 1] before exposure and noise of the surface seen along d_W.
  double Shade(const Eigen::Vector3d& d_W, const RayHit& hit) const;

  const Scene& scene_;
  PinholeRadtanCamera camera_;
  uint32_t seed_;
  RenderOptions options_;
  std::vector<Eigen::Vector3f> rays_C_;  // per pixel, row-major; zero where Unproject fails
  std::unique_ptr<Geometry> geometry_;
};

/// The true pose of camera 0 at sequence time t [s] (board slips included): what the renderer and
/// the simulated feature tracks see.
Eigen::Isometry3d TrueCameraPose(const SimulationResult& result, double t);

/// Renders every camera frame of a simulated sequence (the simulator's camera clock: t = f /
/// rate_hz) into `image_dir` as <t_ns>.png and returns the frames for Sequence::images.
/// `progress` (may be empty) gets the fraction done. Throws InputError when a file cannot be
/// written.
std::vector<CameraFrame> RenderSequenceImages(const SimulationResult& result,
                                              const SimulatorOptions& options,
                                              const RenderOptions& render,
                                              const std::string& image_dir,
                                              const std::function<void(double)>& progress = {});

}  // namespace sim
}  // namespace vikd
