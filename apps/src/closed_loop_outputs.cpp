// The closed loop's output files (docs/sim.md, "Outputs"): ground truth and estimate, frames.csv,
// stats.json, and the road-following log and figure.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "closed_loop.hpp"
#include "evaluation.hpp"
#include "plot.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/frontend/stereo_vo.hpp"

namespace quadvio::apps {

void writeRunOutputs(const std::string& dir, const ClosedLoopResult& r) {
  std::filesystem::create_directories(dir);
  std::vector<StampedPose> gt;
  for (const auto& g : r.ground_truth) gt.push_back({g.t_ns, g.T_W_B});
  writeTum(dir + "/groundtruth.tum", gt);
  if (!r.estimate.empty()) writeTum(dir + "/estimate.tum", r.estimate);
  // EuRoC's 17-column ground-truth layout (timestamp [ns], p, q w x y z, v, b_g, b_a), so that
  // `quadvio eval --gt groundtruth.csv` and the tools of the field read it as EuRoC ground truth.
  std::ofstream csv(dir + "/groundtruth.csv");
  csv << "#timestamp [ns],p_x [m],p_y [m],p_z [m],q_w,q_x,q_y,q_z,v_x [m s^-1],v_y [m s^-1],"
         "v_z [m s^-1],b_w_x [rad s^-1],b_w_y [rad s^-1],b_w_z [rad s^-1],b_a_x [m s^-2],"
         "b_a_y [m s^-2],b_a_z [m s^-2]\n";
  csv.precision(17);
  for (const auto& g : r.ground_truth) {
    const Vec3& p = g.T_W_B.translation();
    const Quat& q = g.T_W_B.quaternion();
    csv << g.t_ns;
    for (double v :
         {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z(), g.v_W_m_s.x(), g.v_W_m_s.y(),
          g.v_W_m_s.z(), g.bias_gyro_rad_s.x(), g.bias_gyro_rad_s.y(), g.bias_gyro_rad_s.z(),
          g.bias_accel_m_s2.x(), g.bias_accel_m_s2.y(), g.bias_accel_m_s2.z()})
      csv << "," << v;
    csv << "\n";
  }
  if (!csv) throw Error(dir + "/groundtruth.csv: write failed");
  // Per camera frame: what the estimator said, what was true and what the VO measured.
  std::ofstream fr(dir + "/frames.csv");
  fr << "t_s,status,p_x_m,p_y_m,p_z_m,v_x_m_s,v_y_m_s,v_z_m_s,true_p_x_m,true_p_y_m,true_p_z_m,"
        "true_v_x_m_s,true_v_y_m_s,true_v_z_m_s,vo_status,vo_p_x_m,vo_p_y_m,vo_p_z_m,"
        "roll_deg,pitch_deg,yaw_deg,true_roll_deg,true_pitch_deg,true_yaw_deg,vo_roll_deg,"
        "vo_pitch_deg,vo_yaw_deg,ultrasonic_z_m,pad_status\n";
  fr.precision(9);
  // Euler angles (roll, pitch, yaw of R = Rz Ry Rx) in degrees: Fig. 7.9 compares the VO's with
  // the IMU's (the book filters' estimate carries the attitude sensor's).
  const auto rpyDeg = [](const SE3& T) {
    return Vec3(rollPitchYawFromRotation(T.rotationMatrix()) * 180.0 / M_PI);
  };
  for (const EstimatePair& p : r.estimate_vs_truth) {
    fr << toSeconds(p.truth.t_ns) << "," << toString(p.estimate.status);
    const Vec3 pe = p.estimate.T_W_B.translation(), pt = p.truth.T_W_B.translation();
    for (const Vec3* v : {&pe, &p.estimate.v_W_m_s, &pt, &p.truth.v_W_m_s})
      fr << "," << v->x() << "," << v->y() << "," << v->z();
    if (p.vo) {
      const Vec3 pv = p.vo->T_W_B.translation();
      fr << "," << frontend::toString(p.vo->status) << "," << pv.x() << "," << pv.y() << ","
         << pv.z();
    } else {
      fr << ",none,,,";
    }
    const Vec3 re = rpyDeg(p.estimate.T_W_B), rt = rpyDeg(p.truth.T_W_B);
    fr << "," << re.x() << "," << re.y() << "," << re.z() << "," << rt.x() << "," << rt.y() << ","
       << rt.z();
    if (p.vo) {
      const Vec3 rv = rpyDeg(p.vo->T_W_B);
      fr << "," << rv.x() << "," << rv.y() << "," << rv.z();
    } else {
      fr << ",,,";
    }
    fr << ",";
    if (p.ultrasonic_z_m) fr << *p.ultrasonic_z_m;
    fr << ",";
    if (p.pad_status) fr << statusName(*p.pad_status);
    fr << "\n";
  }
  if (!fr) throw Error(dir + "/frames.csv: write failed");
  nlohmann::ordered_json j;
  j["sim_s"] = r.sim_s;
  j["wall_s"] = r.wall_s;
  j["realtime_factor"] = r.wall_s > 0 ? r.sim_s / r.wall_s : 0.0;
  j["camera_frames"] = r.camera_frames;
  j["frontend_gyro_prior_frames"] = r.gyro_prior_frames;
  j["mean_features"] = r.mean_features;
  j["crashed"] = r.crashed;
  j["nonfinite_withheld"] = r.nonfinite_withheld;
  j["attitude_freezes"] = r.attitude_freezes;
  // Health (issue 18): frames per status, and the first frame of each status change with its
  // reason (at most 50).
  {
    nlohmann::ordered_json counts, changes = nlohmann::json::array();
    for (const StateEstimate::Status s : kAllStatuses) counts[toString(s)] = 0;
    std::string last;
    for (const EstimatePair& p : r.estimate_vs_truth) {
      const std::string st = toString(p.estimate.status);
      counts[st] = counts[st].get<int>() + 1;
      const std::string key = st + ":" + p.estimate.status_reason.substr(0, 20);
      if (key != last && changes.size() < 50) {
        changes.push_back({{"t_s", toSeconds(p.truth.t_ns)},
                           {"status", st},
                           {"reason", p.estimate.status_reason}});
      }
      last = key;
    }
    j["status_frames"] = counts;
    j["status_changes"] = changes;
  }
  if (r.crashed) j["crashed_at_s"] = r.crashed_at_s;
  // Estimator timing: the update's wall time per frame, and the sliding window's own parts
  // (thread CPU time per update), median and 99th percentile.
  j["update_ms"] = medianP99Json(r.update_ms);
  if (!r.backend_stage_ms.empty()) {
    nlohmann::ordered_json stages;
    for (const char* k : {"build", "solve", "covariance", "marginalisation", "update"}) {
      const auto it = r.backend_stage_ms.find(k);
      if (it == r.backend_stage_ms.end()) continue;
      stages[k] = medianP99Json(it->second);
    }
    j["backend_stage_ms"] = stages;
  }
  if (r.road_stats) {
    const RoadStats& st = *r.road_stats;
    j["road_engaged_at_s"] = st.engaged_at_s;
    j["road_window_s"] = st.window_s;
    j["lateral_mean_m"] = st.lateral_mean_m;
    j["lateral_std_m"] = st.lateral_std_m;
    j["altitude_mean_m"] = st.altitude_mean_m;
    j["altitude_std_m"] = st.altitude_std_m;
    j["forward_speed_m_s"] = st.forward_speed_m_s;
    j["forward_speed_setpoint_m_s"] = st.forward_speed_ref_m_s;
    j["forward_flow_px_s"] = st.forward_flow_px_s;
    j["forward_flow_setpoint_px_s"] = st.forward_flow_ref_px_s;
    j["forward_speed_error_pct"] = st.forward_speed_error_pct;
    j["along_drift_m"] = st.along_drift_m;
    j["road_frames"] = {{"total", st.frames},
                        {"ok", st.frames_ok},
                        {"degraded", st.frames_degraded},
                        {"lost", st.frames_lost}};
  }
  if (!r.road_log.empty()) {
    std::ofstream rc(dir + "/road.csv");
    rc << "t_s,engaged,obs_status,obs_problem,omega_px,varsigma_px,road_angle_deg,state_status,"
          "inv_omega_1_px,inv_omega_rate_1_px_s,varsigma_rate_px_s,forward_flow_px_s,"
          "flow_valid,est_camera_z_m,est_lateral_m,true_camera_z_m,true_lateral_m,"
          "true_forward_m_s,true_forward_flow_px_s,true_yaw_rel_deg,forward_flow_ref_px_s\n";
    rc.precision(9);
    for (const RoadLogRow& row : r.road_log) {
      const RoadObservation& ob = row.observation;
      const RoadState& s = row.state;
      const double z = s.K_im_1_px_m > 0 ? s.inv_omega_1_px / s.K_im_1_px_m : 0.0;
      const double f = ob.f_px;
      rc << row.t_s << "," << (row.engaged ? 1 : 0) << "," << statusName(ob.status) << ","
         << static_cast<int>(ob.problem) << "," << ob.omega_px << "," << ob.varsigma_px << ","
         << ob.road_angle_rad * 180 / M_PI << "," << statusName(s.status) << "," << s.inv_omega_1_px
         << "," << s.inv_omega_rate_1_px_s << "," << s.varsigma_rate_px_s << ","
         << s.forward_flow_px_s << "," << (s.flow_valid ? 1 : 0) << "," << z << ","
         << (f > 0 ? s.varsigma_px * z / f : 0.0) << "," << row.true_camera_z_m << ","
         << row.true_lateral_m << "," << row.true_forward_m_s << ","
         << (row.true_camera_z_m > 0 && f > 0 ? f * row.true_forward_m_s / row.true_camera_z_m
                                              : 0.0)
         << "," << row.true_yaw_rel_rad * 180 / M_PI << "," << row.forward_flow_ref_px_s << "\n";
    }
    if (!rc) throw Error(dir + "/road.csv: write failed");
  }
  writeJsonFile(dir + "/stats.json", j);
}

void writeRoadFigure(const std::string& dir, const ClosedLoopResult& r) {
  // As Figs. 6.15-6.16 / 6.18-6.19: lateral position, altitude and forward speed against time;
  // the truth (every downward frame) and what the road estimator measured.
  Series lat_true{"true (camera right of the barrier)", {}, {}}, lat_est{"road estimator", {}, {}};
  Series z_true{"true camera height", {}, {}}, z_est{"(1/omega) / K_im", {}, {}};
  Series v_true{"true f v / z", {}, {}}, v_est{"estimator (flow)", {}, {}},
      v_ref{"set-point", {}, {}};
  for (const RoadLogRow& row : r.road_log) {
    const RoadState& s = row.state;
    const double f = row.observation.f_px;
    lat_true.x.push_back(row.t_s);
    lat_true.y.push_back(row.true_lateral_m);
    z_true.x.push_back(row.t_s);
    z_true.y.push_back(row.true_camera_z_m);
    v_true.x.push_back(row.t_s);
    v_true.y.push_back(
        row.true_camera_z_m > 0 && f > 0 ? f * row.true_forward_m_s / row.true_camera_z_m : 0.0);
    v_ref.x.push_back(row.t_s);
    v_ref.y.push_back(row.engaged ? row.forward_flow_ref_px_s : 0.0);
    if (s.status != VisionStatus::kLost && s.K_im_1_px_m > 0 && f > 0) {
      const double z = s.inv_omega_1_px / s.K_im_1_px_m;
      lat_est.x.push_back(row.t_s);
      lat_est.y.push_back(s.varsigma_px * z / f);
      z_est.x.push_back(row.t_s);
      z_est.y.push_back(z);
      if (s.flow_valid) {
        v_est.x.push_back(row.t_s);
        v_est.y.push_back(s.forward_flow_px_s);
      }
    }
  }
  plotPanels(dir + "/road.png", "road following (§6.3.5)",
             {Panel{"lateral position", "t [s]", "m", {lat_true, lat_est}},
              Panel{"altitude", "t [s]", "m", {z_true, z_est}},
              Panel{"forward optical-flow speed", "t [s]", "px/s", {v_true, v_est, v_ref}}});
}

}  // namespace quadvio::apps
