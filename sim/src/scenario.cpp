#include "quadvio/sim/scenario.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "quadvio/core/asl_dataset.hpp"

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace fs = std::filesystem;

namespace quadvio::sim {

namespace {

std::string resolve(const std::string& base_file, const std::string& rel) {
  const fs::path p(rel);
  if (p.is_absolute()) return p.string();
  return fs::weakly_canonical(fs::path(base_file).parent_path() / p).string();
}

Vec3 vec3(const ConfigNode& c, const std::string& key) {
  const auto v = c.getDoubleList(key, 3);
  return Vec3(v[0], v[1], v[2]);
}

constexpr double kDeg = M_PI / 180.0;

}  // namespace

const ScenarioSetpoint& Scenario::setpointAt(double t_s) const {
  const ScenarioSetpoint* best = &setpoints.front();
  for (const auto& s : setpoints) {
    if (s.t_s <= t_s) best = &s;
  }
  return *best;
}

SimulatorConfig Scenario::simulatorConfig(std::uint64_t run_seed) const {
  SimulatorConfig c;
  c.vehicle = vehicle;
  c.sensors = sensors;
  c.seed = run_seed;
  c.wind = wind;
  c.turbulence_force_std_N = turbulence_force_std_N;
  c.turbulence_time_constant_s = turbulence_time_constant_s;
  // Resting on the floor: the collision box's bottom at z = 0.
  Vec3 p0 = initial_p_W_m;
  if (p0.z() < vehicle.collision_half_extents_m.z()) p0.z() = vehicle.collision_half_extents_m.z();
  c.initial_T_W_B = SE3(expSO3(Vec3(0, 0, initial_yaw_rad)), p0);
  return c;
}

std::vector<StampedPose> readTrajectoryFile(const std::string& path) {
  Track t = readTrack(path);
  if (!t.has_orientation) {
    throw DatasetError(path +
                       ": positions only (t,x,y,z); a replay of it needs attitude: flatness");
  }
  return std::move(t.poses);
}

SceneOptions readSceneOptions(const ConfigNode& c) {
  c.requireOnlyKeys({"seed", "room", "texels_per_m", "wall_texture", "box_texture", "random_boxes",
                     "boxes", "posters", "landing_pad", "road"});
  SceneOptions o;
  o.seed = static_cast<std::uint32_t>(c.getIntOr("seed", o.seed, 0, 4294967295LL));
  if (c.has("room")) {
    const ConfigNode r = c.child("room");
    r.requireOnlyKeys({"min_m", "max_m"});
    o.room_min_W = vec3(r, "min_m");
    o.room_max_W = vec3(r, "max_m");
    if (!((o.room_max_W - o.room_min_W).minCoeff() > 0.5)) {
      throw ConfigError(r.where("max_m") + ": the room must be larger than 0.5 m on every axis");
    }
  }
  o.texels_per_m = c.getDoubleOr("texels_per_m", o.texels_per_m, 1.0, 1000.0);
  const auto mosaic = [&](const std::string& key, MosaicOptions* m) {
    if (!c.has(key)) return;
    const ConfigNode t = c.child(key);
    t.requireOnlyKeys({"cell_m", "subdivide_probability", "min_contrast"});
    m->cell_m = t.getDoubleOr("cell_m", m->cell_m, 0.01, 10.0);
    m->subdivide_probability =
        t.getDoubleOr("subdivide_probability", m->subdivide_probability, 0.0, 1.0);
    m->min_contrast = static_cast<int>(t.getIntOr("min_contrast", m->min_contrast, 0, 510));
  };
  mosaic("wall_texture", &o.wall_mosaic);
  mosaic("box_texture", &o.box_mosaic);
  const auto range2 = [](const ConfigNode& n, const std::string& key, Eigen::Vector2d* v) {
    if (!n.has(key)) return;
    const auto r = n.getDoubleList(key, 2);
    if (!(r[0] > 0.0) || !(r[1] >= r[0])) {
      throw ConfigError(n.where(key) + ": expected [min, max] with 0 < min <= max");
    }
    *v = Eigen::Vector2d(r[0], r[1]);
  };
  if (c.has("random_boxes")) {
    const ConfigNode b = c.child("random_boxes");
    b.requireOnlyKeys({"count", "half_width_m", "height_m", "wall_gap_m", "keep_clear"});
    o.num_boxes = static_cast<int>(b.getIntOr("count", o.num_boxes, 0, 10000));
    range2(b, "half_width_m", &o.box_half_width_m);
    range2(b, "height_m", &o.box_height_m);
    o.box_wall_gap_m = b.getDoubleOr("wall_gap_m", o.box_wall_gap_m, 0.0, 100.0);
    if (b.has("keep_clear")) {
      o.keep_clear_W.clear();
      for (const ConfigNode& k : b.childList("keep_clear")) {
        k.requireOnlyKeys({"min_m", "max_m"});
        const auto lo = k.getDoubleList("min_m", 2), hi = k.getDoubleList("max_m", 2);
        if (!(hi[0] >= lo[0]) || !(hi[1] >= lo[1])) {
          throw ConfigError(k.where("max_m") + ": must not be below min_m");
        }
        o.keep_clear_W.push_back({Eigen::Vector2d(lo[0], lo[1]), Eigen::Vector2d(hi[0], hi[1])});
      }
    }
  }
  if (c.has("boxes")) {
    for (const ConfigNode& b : c.childList("boxes")) {
      b.requireOnlyKeys({"name", "centre_m", "size_m", "yaw_deg"});
      FixedBox f;
      f.name = b.getString("name");
      const auto ctr = b.getDoubleList("centre_m", 2);
      f.centre_W = Eigen::Vector2d(ctr[0], ctr[1]);
      f.size_m = vec3(b, "size_m");
      if (!(f.size_m.minCoeff() > 0.0)) {
        throw ConfigError(b.where("size_m") + ": sizes must be positive");
      }
      f.yaw_rad = b.getDoubleOr("yaw_deg", 0.0, -360.0, 360.0) * kDeg;
      o.fixed_boxes.push_back(f);
    }
  }
  if (c.has("posters")) {
    for (const ConfigNode& p : c.childList("posters")) {
      p.requireOnlyKeys({"file"});
      const std::string file = resolve(c.file(), p.getString("file"));
      if (!fs::is_regular_file(file)) {
        throw ConfigError(p.where("file") + ": file not found: " + file);
      }
      o.poster_paths.push_back(file);
    }
  }
  const auto xy = [](const ConfigNode& n, const std::string& key, Eigen::Vector2d* v) {
    if (!n.has(key)) return;
    const auto r = n.getDoubleList(key, 2);
    *v = Eigen::Vector2d(r[0], r[1]);
  };
  if (c.has("landing_pad")) {
    const ConfigNode p = c.child("landing_pad");
    p.requireOnlyKeys({"enabled", "centre_m", "yaw_deg"});
    o.landing_pad = p.getBool("enabled");
    xy(p, "centre_m", &o.landing_pad_centre_W);
    o.landing_pad_yaw_rad = p.getDoubleOr("yaw_deg", 0.0, -360.0, 360.0) * kDeg;
  }
  if (c.has("road")) {
    const ConfigNode r = c.child("road");
    r.requireOnlyKeys({"enabled", "origin_m", "length_m", "width_m", "dark_patch"});
    o.road = r.getBool("enabled");
    xy(r, "origin_m", &o.road_origin_W);
    o.road_pattern.length_m = r.getDoubleOr("length_m", o.road_pattern.length_m, 0.1, 1000.0);
    o.road_pattern.width_m = r.getDoubleOr("width_m", o.road_pattern.width_m, 0.5, 100.0);
    if (r.has("dark_patch")) {
      // A dark band across the road (the road detector's bad-input case, issue 19).
      const ConfigNode d = r.child("dark_patch");
      d.requireOnlyKeys({"enabled", "along_m"});
      o.road_pattern.dark_patch = d.getBool("enabled");
      xy(d, "along_m", &o.road_pattern.dark_patch_v_m);
      if (o.road_pattern.dark_patch &&
          !(o.road_pattern.dark_patch_v_m[1] > o.road_pattern.dark_patch_v_m[0])) {
        throw ConfigError(d.where("along_m") + ": expected [start, end] with start < end");
      }
    }
  }
  return o;
}

SceneOptions loadSceneOptions(const std::string& path) {
  return readSceneOptions(ConfigNode::loadFile(path));
}

namespace {

/// The optional `scene:` key: a mapping, or the path of a scene file relative to the scenario.
void readScene(const ConfigNode& c, const std::string& path, Scenario* s) {
  if (!c.has("scene")) return;
  bool is_file = true;
  std::string file;
  try {
    file = c.getString("scene");
  } catch (const ConfigError&) {
    is_file = false;
  }
  if (is_file) {
    s->scene_file = resolve(path, file);
    if (!fs::is_regular_file(s->scene_file)) {
      throw ConfigError(c.where("scene") + ": file not found: " + s->scene_file);
    }
    s->scene = loadSceneOptions(s->scene_file);
  } else {
    s->scene_file = path;
    s->scene = readSceneOptions(c.child("scene"));
  }
}

/// A point inside the scene's room (its box, boundary included).
bool insideRoom(const SceneOptions& o, const Vec3& p) {
  return (p - o.room_min_W).minCoeff() >= 0.0 && (o.room_max_W - p).minCoeff() >= 0.0;
}

std::string fmt(const Vec3& v) {
  char b[96];
  std::snprintf(b, sizeof b, "(%.3f, %.3f, %.3f)", v.x(), v.y(), v.z());
  return b;
}

std::string roomText(const Scenario& s) {
  return "the scene's room " + fmt(s.scene.room_min_W) + ".." + fmt(s.scene.room_max_W) + " m (" +
         (s.scene_file.empty() ? std::string("the default room: no `scene:` section")
                               : "scene from " + s.scene_file) +
         ")";
}

/// The keys both kinds have: duration, seed, and the vehicle and sensor files (loaded).
void readRunKeys(const ConfigNode& c, const std::string& path, Scenario* s) {
  s->duration_s = c.getDouble("duration_s", 0.01, 36000.0);
  s->seed = static_cast<std::uint64_t>(c.getInt("seed", 0));
  s->vehicle_file = resolve(path, c.getString("vehicle"));
  s->sensors_file = resolve(path, c.getString("sensors"));
  s->vehicle = loadVehicleParams(s->vehicle_file);
  s->sensors = loadSensorSuite(s->sensors_file);
  s->sensors.camera.rig_file = resolve(s->sensors_file, s->sensors.camera.rig_file);
}

}  // namespace

std::vector<StampedPose> replayPoses(const Scenario& s) {
  Track tr = readTrack(s.trajectory_file);
  const bool flat = s.attitude == "flatness";
  if (!flat && !tr.has_orientation) {
    throw ConfigError(s.file + ": key 'attitude': " + tr.file +
                      " has positions only (t,x,y,z); use attitude: flatness");
  }
  auto& poses = tr.poses;
  if (s.start_at_origin) {
    const Vec3 shift(-poses.front().T_W_B.translation().x(), -poses.front().T_W_B.translation().y(),
                     0.0);
    for (auto& p : poses) p.T_W_B = SE3(p.T_W_B.quaternion(), p.T_W_B.translation() + shift);
  }
  if (!flat) {
    for (auto& p : poses) p.T_W_B = p.T_W_B * s.T_Btraj_B;
  }
  smoothTrackPositions(&tr, s.smoothing_s);
  scaleTrackTime(&tr, s.time_scale);
  // The replayed part of the path must stay inside the scene.
  const Timestamp t0 = poses.front().t_ns;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (toSeconds(poses[i].t_ns - t0) > s.duration_s) break;
    const Vec3 p = poses[i].T_W_B.translation();
    if (!insideRoom(s.scene, p)) {
      char t_text[64];
      std::snprintf(t_text, sizeof t_text, "%.3f", toSeconds(poses[i].t_ns - t0));
      throw ConfigError(s.file + ": key 'trajectory': the replayed path leaves its scene: pose " +
                        std::to_string(i) + " (" + tr.file + ":" + std::to_string(tr.lines[i]) +
                        ", t = " + t_text + " s into the replay) at " + fmt(p) + " m is outside " +
                        roomText(s) +
                        "; give the scenario a larger `scene:` room or a shorter duration_s");
    }
  }
  if (flat) return flatnessPoses(poses, s.knot_spacing_s, s.yaw, SimulatorConfig{}.gravity_m_s2);
  return std::move(poses);
}

double RoadFollowingPlan::forwardFlowAt(double t_s) const {
  double v = 0.0;
  for (const auto& [t, px_s] : forward_flow_px_s) {
    if (t <= t_s) v = px_s;
  }
  return v;
}

Scenario loadScenario(const std::string& path) {
  const ConfigNode c = ConfigNode::loadFile(path);
  Scenario s;
  s.file = path;
  s.name = c.getString("name");
  s.kind = c.getChoice("kind", {"closed_loop", "replay"});
  if (s.kind == "replay") {
    c.requireOnlyKeys({"name", "kind", "duration_s", "seed", "vehicle", "sensors", "trajectory",
                       "knot_spacing_s", "start_at_origin", "T_Btraj_B", "attitude", "yaw",
                       "smoothing_s", "time_scale", "scene", "faults"});
    readRunKeys(c, path, &s);
    s.trajectory_file = resolve(path, c.getString("trajectory"));
    s.knot_spacing_s = c.getDouble("knot_spacing_s", 0.005, 1.0);
    s.start_at_origin = c.getBool("start_at_origin");
    s.attitude = c.has("attitude") ? c.getChoice("attitude", {"trajectory", "flatness"})
                                   : std::string("trajectory");
    if (s.attitude == "trajectory") {
      if (c.has("yaw")) {
        throw ConfigError(c.where("yaw") + ": only for attitude: flatness");
      }
      try {
        s.T_Btraj_B = SE3::fromMatrix(c.getMatrix("T_Btraj_B", 4, 4), 1e-4);
      } catch (const ConfigError&) {
        throw;
      } catch (const Error& e) {
        throw ConfigError(c.where("T_Btraj_B") + ": " + e.what());
      }
    } else {
      if (c.has("T_Btraj_B")) {
        throw ConfigError(c.where("T_Btraj_B") +
                          ": not with attitude: flatness (the flatness attitude is our body's)");
      }
      const ConfigNode y = c.child("yaw");
      const std::string rule = y.getChoice("rule", {"constant", "velocity", "sinusoid"});
      if (rule == "constant") {
        y.requireOnlyKeys({"rule", "yaw_deg"});
        s.yaw.kind = YawRule::Kind::kConstant;
      } else if (rule == "velocity") {
        y.requireOnlyKeys({"rule", "yaw_deg", "min_speed_m_s", "max_rate_deg_s"});
        s.yaw.kind = YawRule::Kind::kVelocity;
        s.yaw.min_speed_m_s = y.getDouble("min_speed_m_s", 1e-3, 100.0);
        s.yaw.max_rate_rad_s = y.getDouble("max_rate_deg_s", 1.0, 3600.0) * kDeg;
      } else {
        y.requireOnlyKeys({"rule", "yaw_deg", "amplitude_deg", "period_s"});
        s.yaw.kind = YawRule::Kind::kSinusoid;
        s.yaw.amplitude_rad = y.getDouble("amplitude_deg", 0.0, 180.0) * kDeg;
        s.yaw.period_s = y.getDouble("period_s", 0.01, 36000.0);
      }
      s.yaw.yaw_rad = y.getDouble("yaw_deg", -180.0, 180.0) * kDeg;
    }
    s.smoothing_s = c.getDoubleOr("smoothing_s", 0.0, 0.0, 10.0);
    s.time_scale = c.getDoubleOr("time_scale", 1.0, 0.5, 2.0);
    readScene(c, path, &s);
    if (!fs::is_regular_file(s.trajectory_file)) {
      throw ConfigError(c.where("trajectory") + ": file not found: " + s.trajectory_file);
    }
    s.setpoints.push_back({});  // unused; keeps setpointAt() valid
    // Read the track now, so that a bad track or a path leaving the scene fails at load.
    try {
      replayPoses(s);
    } catch (const ConfigError&) {
      throw;
    } catch (const Error& e) {
      throw ConfigError(c.where("trajectory") + ": " + e.what());
    }
    if (c.has("faults")) s.faults = readFaults(c);
    return s;
  }
  c.requireOnlyKeys({"name", "kind", "duration_s", "seed", "vehicle", "sensors",
                     "initial_position_m", "initial_yaw_deg", "setpoints", "wind", "turbulence",
                     "scene", "faults", "road_following"});
  if (c.has("faults")) s.faults = readFaults(c);
  readRunKeys(c, path, &s);
  readScene(c, path, &s);
  s.initial_p_W_m = vec3(c, "initial_position_m");
  if (!insideRoom(s.scene, s.initial_p_W_m)) {
    throw ConfigError(c.where("initial_position_m") + ": " + fmt(s.initial_p_W_m) +
                      " m is outside " + roomText(s));
  }
  s.initial_yaw_rad = c.getDouble("initial_yaw_deg", -180.0, 180.0) * kDeg;

  for (const ConfigNode& e : c.childList("setpoints")) {
    e.requireOnlyKeys({"t_s", "position_m", "yaw_deg"});
    ScenarioSetpoint sp;
    sp.t_s = e.getDouble("t_s", 0.0, s.duration_s);
    sp.p_W_m = vec3(e, "position_m");
    sp.yaw_rad = e.getDouble("yaw_deg", -180.0, 180.0) * kDeg;
    if (!insideRoom(s.scene, sp.p_W_m)) {
      throw ConfigError(e.where("position_m") + ": " + fmt(sp.p_W_m) + " m is outside " +
                        roomText(s));
    }
    if (!s.setpoints.empty() && sp.t_s <= s.setpoints.back().t_s) {
      throw ConfigError(e.where("t_s") + ": set-point times must increase");
    }
    s.setpoints.push_back(sp);
  }
  if (s.setpoints.empty() || s.setpoints.front().t_s != 0.0) {
    throw ConfigError(c.where("setpoints") + ": the first set-point must be at t_s: 0");
  }
  if (c.has("road_following")) {
    const ConfigNode r = c.child("road_following");
    r.requireOnlyKeys({"engage_s", "settle_s", "controller", "forward_flow"});
    RoadFollowingPlan& plan = s.road_following;
    plan.enabled = true;
    plan.engage_s = r.getDouble("engage_s", 0.0, s.duration_s);
    plan.settle_s = r.getDouble("settle_s", 0.0, s.duration_s);
    plan.controller_file = resolve(path, r.getString("controller"));
    if (!fs::is_regular_file(plan.controller_file)) {
      throw ConfigError(r.where("controller") + ": file not found: " + plan.controller_file);
    }
    for (const ConfigNode& e : r.childList("forward_flow")) {
      e.requireOnlyKeys({"t_s", "px_s"});
      const double t = e.getDouble("t_s", 0.0, s.duration_s);
      if (!plan.forward_flow_px_s.empty() && t <= plan.forward_flow_px_s.back().first) {
        throw ConfigError(e.where("t_s") + ": forward-flow set-point times must increase");
      }
      plan.forward_flow_px_s.emplace_back(t, e.getDouble("px_s", -2000.0, 2000.0));
    }
    if (!s.scene.road) {
      throw ConfigError(r.where("engage_s") + ": road_following needs a scene with a road");
    }
  }
  for (const ConfigNode& e : c.childList("wind")) {
    e.requireOnlyKeys({"start_s", "duration_s", "force_N"});
    WindGust g;
    g.start_s = e.getDouble("start_s", 0.0, s.duration_s);
    g.duration_s = e.getDouble("duration_s", 0.0, s.duration_s);
    g.force_W_N = vec3(e, "force_N");
    s.wind.push_back(g);
  }
  if (c.has("turbulence")) {
    const ConfigNode t = c.child("turbulence");
    t.requireOnlyKeys({"force_std_N", "time_constant_s"});
    s.turbulence_force_std_N = vec3(t, "force_std_N");
    if (s.turbulence_force_std_N.minCoeff() < 0.0) {
      throw ConfigError(t.where("force_std_N") + ": must not be negative");
    }
    s.turbulence_time_constant_s = t.getDouble("time_constant_s", 0.01, 100.0);
  }
  return s;
}

}  // namespace quadvio::sim
