#include "compare_report.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "evaluation.hpp"
#include "plot.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps {

namespace {
using Json = nlohmann::ordered_json;
}  // namespace

BookTableStats bookTableStats(const std::vector<control::FlightSample>& samples,
                              Timestamp from_ns) {
  BookTableStats b;
  std::vector<double> v[6];
  for (const auto& s : samples) {
    if (s.t_ns < from_ns) continue;
    const Vec3 e = s.p_W_m - s.setpoint.p_W_m;
    const double yaw_err = std::remainder(s.rpy_rad.z() - s.setpoint.yaw_rad, 2.0 * M_PI);
    const double row[6] = {e.x(),
                           e.y(),
                           e.z(),
                           s.rpy_rad.x() * 180.0 / M_PI,
                           s.rpy_rad.y() * 180.0 / M_PI,
                           yaw_err * 180.0 / M_PI};
    if (!std::isfinite(row[0] + row[1] + row[2] + row[3] + row[4] + row[5])) continue;
    for (int i = 0; i < 6; ++i) v[i].push_back(row[i]);
  }
  b.samples = v[0].size();
  if (b.samples == 0) return b;
  double* mean[6] = {&b.x_mean_m,      &b.y_mean_m,       &b.ez_mean_m,
                     &b.roll_mean_deg, &b.pitch_mean_deg, &b.yaw_mean_deg};
  double* sd[6] = {&b.x_std_m,      &b.y_std_m,       &b.ez_std_m,
                   &b.roll_std_deg, &b.pitch_std_deg, &b.yaw_std_deg};
  for (int i = 0; i < 6; ++i) {
    *mean[i] = control::mean(v[i]);
    *sd[i] = control::standardDeviation(v[i]);
  }
  return b;
}

std::vector<std::pair<std::string, double>> bookTableFields(const BookTableStats& s,
                                                            const std::string& prefix) {
  return {{prefix + "x_mean_m", s.x_mean_m},
          {prefix + "x_std_m", s.x_std_m},
          {prefix + "y_mean_m", s.y_mean_m},
          {prefix + "y_std_m", s.y_std_m},
          {prefix + "ez_mean_m", s.ez_mean_m},
          {prefix + "ez_std_m", s.ez_std_m},
          {prefix + "roll_mean_deg", s.roll_mean_deg},
          {prefix + "roll_std_deg", s.roll_std_deg},
          {prefix + "pitch_mean_deg", s.pitch_mean_deg},
          {prefix + "pitch_std_deg", s.pitch_std_deg},
          {prefix + "yaw_mean_deg", s.yaw_mean_deg},
          {prefix + "yaw_std_deg", s.yaw_std_deg}};
}

void writeCompareReport(const std::string& report_dir, const CompareSummary& s) {
  const auto& cells = s.cells;
  const auto& names = s.names;
  const auto& seeds = s.seeds;
  const auto& table = s.table;
  const auto& failed_runs = s.failed_runs;
  const std::string& scenario = s.scenario;
  const std::string& controller = s.controller;
  const double latency_s = s.latency_s;
  const double settle_s = s.settle_s;
  const std::uint64_t first_seed = *seeds.begin();
  char buf[64];
  namespace fs = std::filesystem;
  fs::create_directories(report_dir);
  // Figures like Figs. 7.13-7.21 for the first seed: per estimator, x-y positions and the z
  // error, velocities estimated vs true, Euler angles; and all estimators overlaid.
  const auto column = [](const Json& c, const std::string& name) {
    std::vector<double> v;
    for (const Json& x : c["series"][name]) v.push_back(numberFromJson(x));
    return v;
  };
  std::vector<Panel> pos(3), vel(3), ang(3);
  const char* axes[3] = {"x", "y", "z"};
  const char* angn[3] = {"roll", "pitch", "yaw"};
  const char* angc[3] = {"true_roll_deg", "true_pitch_deg", "true_yaw_deg"};
  for (int a = 0; a < 3; ++a) {
    pos[a] = {std::string("true ") + axes[a] + " of each flight [m]", "t [s]", "m", {}};
    vel[a] = {std::string("v") + axes[a] + " error, estimated - true [m/s]", "t [s]", "m/s", {}};
    ang[a] = {std::string(angn[a]) + " of the vehicle [deg]", "t [s]", "deg", {}};
  }
  std::vector<std::string> per_estimator_pngs;
  for (const auto& n : names) {
    for (const Json& c : cells) {
      if (c["estimator"] != n || c["seed"].get<std::uint64_t>() != first_seed) continue;
      const std::vector<double> t_s = column(c, "t_s");
      std::vector<Panel> ppos(3), pvel(3), pang(3);
      for (int a = 0; a < 3; ++a) {
        std::vector<double> est = column(c, std::string("p_") + axes[a] + "_m");
        std::vector<double> tru = column(c, std::string("true_p_") + axes[a] + "_m");
        std::string title = std::string(axes[a]) + " position [m]";
        if (a == 2) {
          // The book plots the altitude as the error e_z = z - z_d.
          const std::vector<double> zd = column(c, "setpoint_z_m");
          for (size_t i = 0; i < est.size(); ++i) {
            est[i] -= zd[i];
            tru[i] -= zd[i];
          }
          title = "z error e_z = z - z_d [m]";
        }
        ppos[a] = {title, "t [s]", "m", {{"true", t_s, tru}, {n + " estimate", t_s, est}}};
        const std::vector<double> ve = column(c, std::string("v_") + axes[a] + "_m_s");
        const std::vector<double> vt = column(c, std::string("true_v_") + axes[a] + "_m_s");
        pvel[a] = {std::string("v") + axes[a] + " [m/s]",
                   "t [s]",
                   "m/s",
                   {{"true", t_s, vt}, {n + " estimate", t_s, ve}}};
        const std::vector<double> an = column(c, angc[a]);
        pang[a] = {std::string(angn[a]) + " [deg]", "t [s]", "deg", {{"vehicle", t_s, an}}};
        // Each estimator flew its own flight: the overlays show what each vehicle did and each
        // estimate's error against the truth of its own flight.
        std::vector<double> dv = ve;
        for (size_t i = 0; i < dv.size(); ++i) dv[i] -= vt[i];
        pos[a].series.push_back({n, t_s, column(c, std::string("true_p_") + axes[a] + "_m")});
        vel[a].series.push_back({n, t_s, dv});
        ang[a].series.push_back({n, t_s, an});
      }
      const std::string seed_txt = " (seed " + std::to_string(first_seed) + ")";
      plotPanels(report_dir + "/" + n + "_positions.png",
                 n + ": x-y positions and z error" + seed_txt, ppos, 1000, 220);
      plotPanels(report_dir + "/" + n + "_velocities.png",
                 n + ": velocities, estimated vs true" + seed_txt, pvel, 1000, 220);
      plotPanels(report_dir + "/" + n + "_angles.png", n + ": Euler angles" + seed_txt, pang, 1000,
                 220);
      per_estimator_pngs.push_back(n);
    }
  }
  plotPanels(report_dir + "/positions.png", "Where each vehicle flew (true position)", pos);
  plotPanels(report_dir + "/velocities.png", "Velocity error of each estimator", vel);
  plotPanels(report_dir + "/angles.png", "Euler angles of the vehicle, per estimator", ang);

  // index.html: the tables and the figures.
  std::ofstream h(report_dir + "/index.html");
  h << "<!DOCTYPE html><html><head><meta charset='utf-8'><title>quadvio compare: " << scenario
    << "</title><style>body{font-family:sans-serif;margin:2em;max-width:1400px}"
    << "table{border-collapse:collapse;margin-bottom:1em}td,th{border:1px solid #999;"
    << "padding:3px 8px;text-align:right}th{background:#eee}td.name,th.name{text-align:left}"
    << "figure{margin:0 0 1.5em 0}figcaption{font-weight:bold;margin-bottom:4px}"
    << "img{max-width:100%;border:1px solid #ccc}.grid{display:grid;"
    << "grid-template-columns:repeat(auto-fit,minmax(900px,1fr));gap:8px}</style></head><body>\n"
    << "<h1>Estimator comparison: " << scenario << "</h1>\n<p>" << s.camera_mode << " mode ("
    << (s.camera_mode == "images" ? "rendered stereo images, real frontend"
                                  : "projected landmarks with pixel noise")
    << "), " << seeds.size() << " seed(s) (";
  for (auto it = seeds.begin(); it != seeds.end(); ++it)
    h << (it == seeds.begin() ? "" : ", ") << *it;
  std::snprintf(buf, sizeof(buf), "%.1f", latency_s * 1e3);
  h << "), controller " << controller << ", estimate latency " << buf << " ms; figures after "
    << settle_s
    << " s. Means over seeds (failed runs excluded from the means, counted as failures).</p>\n";
  auto htmlTable = [&](const std::string& title,
                       const std::vector<std::pair<std::string, std::string>>& ks) {
    h << "<h2>" << title << "</h2><table><tr><th class='name'>estimator</th>";
    for (const auto& k : ks) h << "<th>" << k.second << "</th>";
    h << "</tr>\n";
    for (const auto& n : names) {
      h << "<tr><th class='name'>" << n << "</th>";
      for (const auto& k : ks) {
        const auto row = table.find(n);
        const auto cell = row == table.end() ? std::map<std::string, double>::const_iterator()
                                             : row->second.find(k.first);
        const double v = row != table.end() && cell != row->second.end() ? cell->second : 0.0;
        if (k.first == "failures") {
          std::snprintf(buf, sizeof(buf), "%d / %zu", static_cast<int>(v), seeds.size());
          h << "<td>" << buf << "</td>";
        } else if (std::isfinite(v)) {
          std::snprintf(buf, sizeof(buf), "%.4f", v);
          h << "<td>" << buf << "</td>";
        } else {
          h << "<td>-</td>";
        }
      }
      h << "</tr>\n";
    }
    h << "</table>\n";
  };
  htmlTable("Table 7.1 analogue: means of the true flight", {{"roll_mean_deg", "roll [deg]"},
                                                             {"pitch_mean_deg", "pitch [deg]"},
                                                             {"yaw_mean_deg", "yaw [deg]"},
                                                             {"x_mean_m", "X [m]"},
                                                             {"y_mean_m", "Y [m]"},
                                                             {"ez_mean_m", "e<sub>z</sub> [m]"}});
  // As the book computed its tables (it had no ground truth): statistics of the estimate.
  htmlTable("Table 7.1 as the book computed it: means of the estimate",
            {{"est_roll_mean_deg", "roll [deg]"},
             {"est_pitch_mean_deg", "pitch [deg]"},
             {"est_yaw_mean_deg", "yaw [deg]"},
             {"est_x_mean_m", "X [m]"},
             {"est_y_mean_m", "Y [m]"},
             {"est_ez_mean_m", "e<sub>z</sub> [m]"}});
  htmlTable("Table 7.2 as the book computed it: standard deviations of the estimate",
            {{"est_roll_std_deg", "roll [deg]"},
             {"est_pitch_std_deg", "pitch [deg]"},
             {"est_yaw_std_deg", "yaw [deg]"},
             {"est_x_std_m", "X [m]"},
             {"est_y_std_m", "Y [m]"},
             {"est_ez_std_m", "e<sub>z</sub> [m]"}});
  htmlTable("Table 7.2 analogue: standard deviations of the true flight",
            {{"roll_std_deg", "roll [deg]"},
             {"pitch_std_deg", "pitch [deg]"},
             {"yaw_std_deg", "yaw [deg]"},
             {"x_std_m", "X [m]"},
             {"y_std_m", "Y [m]"},
             {"ez_std_m", "e<sub>z</sub> [m]"}});
  std::vector<std::pair<std::string, std::string>> truth_cols = {
      {"vel_rmse_mps", "velocity RMSE [m/s]"},
      {"pos_rmse_m", "position RMSE [m]"},
      {"ate_m", "ATE (pos+yaw) [m]"},
      {"nees_pos", "NEES (position)"},
      {"update_ms_median", "update median [ms]"},
      {"update_ms_p99", "update p99 [ms]"}};
  if (s.camera_mode == "images") {
    truth_cols.push_back({"frontend_ms_median", "frontend median [ms]"});
    truth_cols.push_back({"frontend_ms_p99", "frontend p99 [ms]"});
  }
  truth_cols.push_back({"failures", "failures"});
  htmlTable("Against ground truth", truth_cols);
  if (!failed_runs.empty()) {
    h << "<p>Failed runs (vehicle crashed, or the estimate more than 2 m off the truth):";
    for (const Json& fr : failed_runs) {
      std::snprintf(buf, sizeof(buf), "%.2f", fr["max_position_error_m"].get<double>());
      h << " " << fr["estimator"].get<std::string>() << " seed " << fr["seed"] << " ("
        << (fr["crashed"].get<bool>() ? "crashed, " : "") << buf << " m);";
    }
    h << "</p>\n";
  }
  h << s.fault_table_html << "\n";
  h << "<h2>All estimators, seed " << first_seed << "</h2>\n";
  for (const auto& [png, cap] : std::vector<std::pair<std::string, std::string>>{
           {"positions.png", "True position of each estimator's flight"},
           {"velocities.png", "Velocity error (estimate - truth of the same flight)"},
           {"angles.png", "Euler angles of the vehicle"}}) {
    h << "<figure><figcaption>" << cap << "</figcaption><img src='" << png << "' alt='" << png
      << "'></figure>\n";
  }
  h << "<h2>Per estimator, seed " << first_seed
    << " (like Figs. 7.13-7.21: positions and z error, velocities, Euler angles)</h2>\n";
  for (const auto& n : per_estimator_pngs) {
    h << "<h3>" << n << "</h3><div class='grid'>";
    for (const char* kind : {"positions", "velocities", "angles"}) {
      const std::string png = n + "_" + kind + ".png";
      h << "<figure><figcaption>" << kind << "</figcaption><a href='" << png << "'><img src='"
        << png << "' alt='" << png << "'></a></figure>";
    }
    h << "</div>\n";
  }
  h << "</body></html>\n";
  if (!h) throw Error(report_dir + "/index.html: cannot write");
  std::printf("report: %s/index.html\n", report_dir.c_str());
}

}  // namespace quadvio::apps
