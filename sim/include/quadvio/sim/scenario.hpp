#pragma once
// Scenario files (config/scenarios/*.yaml): what to fly, for how long, with which vehicle and
// sensors, set-points over time, disturbances and the seed. Keys in docs/config.md.
#include <string>
#include <vector>

#include "quadvio/core/config.hpp"
#include "quadvio/core/trajectory_io.hpp"
#include "quadvio/core/vehicle.hpp"
#include "quadvio/sim/faults.hpp"
#include "quadvio/sim/replay_track.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/sensors.hpp"
#include "quadvio/sim/simulator.hpp"

namespace quadvio::sim {

struct ScenarioSetpoint {
  double t_s = 0.0;  ///< active from this time until the next set-point
  Vec3 p_W_m = Vec3::Zero();
  double yaw_rad = 0.0;
};

struct Scenario {
  std::string name;
  std::string file;  ///< where it was read from
  std::string kind;  ///< "closed_loop" (only kind so far)
  double duration_s = 0.0;
  std::uint64_t seed = 1;
  std::string vehicle_file;  ///< resolved to an absolute path
  std::string sensors_file;  ///< resolved to an absolute path
  VehicleParams vehicle;
  SensorSuiteParams sensors;          ///< camera.rig_file resolved to an absolute path
  Vec3 initial_p_W_m = Vec3::Zero();  ///< z of the body origin (0: resting on the floor)
  double initial_yaw_rad = 0.0;
  std::vector<ScenarioSetpoint> setpoints;
  std::vector<WindGust> wind;
  Vec3 turbulence_force_std_N = Vec3::Zero();
  double turbulence_time_constant_s = 1.0;
  /// The world: the optional `scene:` section (inline, or the path of a scene file); without
  /// it the default room, SceneOptions{}.
  SceneOptions scene;
  std::string scene_file;  ///< the file the scene was read from ("" without a `scene:` section)
  // kind replay: the recorded trajectory to follow (TUM, EuRoC ground-truth CSV or t,x,y,z CSV).
  std::string trajectory_file;  ///< resolved to an absolute path
  double knot_spacing_s = 0.05;
  bool start_at_origin = true;  ///< shift the trajectory so that it starts above (0, 0)
  SE3 T_Btraj_B;                ///< our body in the trajectory's body frame (attitude trajectory)
  /// Where the orientation comes from: "trajectory" (the track's, through T_Btraj_B) or
  /// "flatness" (thrust direction from the track's acceleration, yaw from `yaw`).
  std::string attitude = "trajectory";
  YawRule yaw;               ///< attitude flatness only
  double smoothing_s = 0.0;  ///< Gaussian smoothing of the track's positions (sigma, s; 0: off)
  double time_scale = 1.0;   ///< the track plays this many times as fast (0.5..2)
  /// Sensor faults (the optional `faults:` list; `--faults FILE` appends a file's).
  std::vector<Fault> faults;

  /// The set-point in force at time t (the last one with t_s <= t).
  const ScenarioSetpoint& setpointAt(double t_s) const;
  /// A simulator configuration for this scenario (seed overridable).
  SimulatorConfig simulatorConfig(std::uint64_t seed) const;
};

/// Reads a trajectory file with orientations: TUM ("t x y z qx qy qz qw", spaces) or an EuRoC
/// ground-truth CSV (commas). Throws DatasetError naming file and line (also for a positions-only
/// track, which needs `attitude: flatness`).
std::vector<StampedPose> readTrajectoryFile(const std::string& path);

/// The poses a replay scenario follows, its sim clock starting at the first: the track read,
/// shifted (start_at_origin), smoothed, time-scaled, its orientation taken through T_Btraj_B or
/// by flatness. Checks that the path (up to duration_s) stays inside the scene's room; throws
/// ConfigError naming the scenario, the track file, the first pose outside (index, line, time).
std::vector<StampedPose> replayPoses(const Scenario& scenario);

/// Reads a `scene:` mapping (keys in docs/config.md; every key optional, defaulting to
/// SceneOptions{}); poster paths are resolved against the node's file. Throws ConfigError.
SceneOptions readSceneOptions(const ConfigNode& node);
/// The same from a scene file (config/scenes/*.yaml).
SceneOptions loadSceneOptions(const std::string& path);

/// Reads a scenario file; the vehicle, sensor and rig files it names are resolved against its
/// folder and read too. Throws ConfigError naming file, line and key.
Scenario loadScenario(const std::string& path);

}  // namespace quadvio::sim
