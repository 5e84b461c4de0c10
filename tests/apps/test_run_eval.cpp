// quadvio run and quadvio eval through the binary: the standing-still micro recording, broken
// datasets (clear message or counted degradation, never a signal), eval's JSON and errors, and a
// short simulated square flight through sim -> run -> eval.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "asl_fixtures.hpp"
#include "cli_runner.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/geometry.hpp"
#include "quadvio/core/image_io.hpp"
#include "quadvio/core/trajectory_io.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace quadvio;
using namespace quadvio::test;

namespace {

nlohmann::json readJson(const fs::path& p) {
  return nlohmann::json::parse(readFile(p));
}

struct StillFigures {
  double max_dev_m = 0.0;    ///< largest distance from the first pose
  double max_yaw_deg = 0.0;  ///< largest yaw difference from the first pose
  double max_rot_deg = 0.0;  ///< largest rotation from the first pose
};

StillFigures stillFigures(const std::vector<StampedPose>& traj) {
  StillFigures f;
  const SE3& T0 = traj.front().T_W_B;
  const double yaw0 = rollPitchYawFromRotation(T0.rotationMatrix()).z();
  for (const auto& p : traj) {
    f.max_dev_m = std::max(f.max_dev_m, (p.T_W_B.translation() - T0.translation()).norm());
    double dyaw = rollPitchYawFromRotation(p.T_W_B.rotationMatrix()).z() - yaw0;
    dyaw = std::remainder(dyaw, 2 * M_PI);
    f.max_yaw_deg = std::max(f.max_yaw_deg, std::abs(dyaw) * 180 / M_PI);
    f.max_rot_deg = std::max(f.max_rot_deg,
                             angularDistance(T0.quaternion(), p.T_W_B.quaternion()) * 180 / M_PI);
  }
  return f;
}

void expectStatsKeys(const nlohmann::json& j) {
  for (const char* k : {"frames", "frames_dropped", "wall_s", "realtime_factor", "frontend_ms",
                        "backend_ms", "init_t_s", "status_counts"}) {
    EXPECT_TRUE(j.contains(k)) << k << " missing in " << j.dump(2);
  }
  for (const char* k : {"frontend_ms", "backend_ms"}) {
    EXPECT_TRUE(j[k].contains("median") && j[k].contains("p99")) << j.dump(2);
  }
}

// Removes the IMU rows with times in (from, to] s after the first row.
void cutImu(const fs::path& dataset, double from_s, double to_s) {
  const fs::path csv = dataset / "mav0" / "imu0" / "data.csv";
  std::istringstream in(readFile(csv));
  std::string line, out;
  long long t0 = -1;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') {
      out += line + "\n";
      continue;
    }
    const long long t = std::stoll(line.substr(0, line.find(',')));
    if (t0 < 0) t0 = t;
    const double s = (t - t0) * 1e-9;
    if (s > from_s && s <= to_s) continue;
    out += line + "\n";
  }
  writeFile(csv, out);
}

}  // namespace

TEST(RunCli, MicroRecordingStandsStillWithEachEstimator) {
  QUADVIO_REQUIRE_DATA(microDataset());
  const fs::path dir = scratchDir("micro");
  const std::vector<ImuSample> imu = AslDataset::open(microDataset()).imu();
  for (const std::string est : {"vo", "kalman", "sliding_window"}) {
    SCOPED_TRACE(est);
    const bool sw = est == "sliding_window";
    const fs::path traj = dir / (est + ".tum"), stats = dir / (est + ".json");
    const fs::path cov = dir / (est + "_cov.csv");
    const CliResult r = runCli("run --dataset " + microDataset() + " --estimator " + est +
                               " --out " + traj.string() + " --stats " + stats.string() +
                               (sw ? " --covariance " + cov.string() : ""));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto j = readJson(stats);
    expectStatsKeys(j);
    // 95 pairs; frame 0 has one IMU sample before it (the IMU starts with the images), so the
    // VO world is levelled from frame 1 on.
    EXPECT_EQ(j["frames"].get<int>() + j["frames_waiting_for_imu"].get<int>(), 95);
    EXPECT_EQ(j["frames_dropped"], 0);
    // The book VO runs only for the estimators that use it (Estimator::usesVo).
    EXPECT_EQ(j["vo_status_counts"].empty(), sw) << j["vo_status_counts"].dump();
    ASSERT_FALSE(j["init_t_s"].is_null());
    const double init_t_s = j["init_t_s"].get<double>();
    // The sliding window initialises itself from a static IMU window (its own thresholds,
    // docs/backend.md); the VO-based estimators start with the first levelled frame.
    if (!sw) {
      EXPECT_LE(init_t_s, 0.5);
    }
    const auto poses = readTum(traj.string());
    // A pose for every frame after initialisation.
    EXPECT_EQ(static_cast<int>(poses.size()),
              j["frames"].get<int>() - j["status_counts"]["not_initialised"].get<int>());
    const StillFigures f = stillFigures(poses);
    // Roll and pitch against the accelerometer: the mean specific force over the poses' time span
    // (the whole run, not only the samples the runner levelled with) must point along +z_W.
    Vec3 f_B = Vec3::Zero();
    for (const ImuSample& s : imu) {
      if (s.t_ns >= poses.front().t_ns && s.t_ns <= poses.back().t_ns) f_B += s.accel_m_s2;
    }
    ASSERT_GT(f_B.norm(), 0.0);
    double max_tilt_deg = 0.0;
    for (const auto& p : poses) {
      const Vec3 up_W = p.T_W_B.quaternion() * f_B.normalized();
      max_tilt_deg = std::max(max_tilt_deg, std::acos(std::min(1.0, up_W.z())) * 180 / M_PI);
    }
    std::printf(
        "[ figures ] run %s on euroc_v1_01_micro: init %.3f s, %zu poses, max deviation from the "
        "first pose %.2f mm, max yaw change %.4f deg, max rotation %.4f deg, max tilt vs the "
        "mean accelerometer %.4f deg, realtime factor %.2f, frontend median %.2f ms, backend "
        "median %.3f ms\n",
        est.c_str(), init_t_s, poses.size(), f.max_dev_m * 1e3, f.max_yaw_deg, f.max_rot_deg,
        max_tilt_deg, j["realtime_factor"].get<double>(), j["frontend_ms"]["median"].get<double>(),
        j["backend_ms"]["median"].get<double>());
    // The targets for this recording (3 mm, 0.1 deg yaw) are for the sliding window; the
    // book VO and the filters on it measured 4.9-6.9 mm and 0.22 deg (docs/evaluation.md). Asserted
    // here: they stay within 1 cm and 0.5 deg, and roll/pitch within the 0.5 deg of the
    // accelerometer's gravity direction. The realtime factor is reported, not asserted.
    EXPECT_LT(f.max_dev_m, 0.010);
    EXPECT_LT(f.max_yaw_deg, 0.5);
    EXPECT_LT(max_tilt_deg, 0.5);
    if (!sw) continue;
    // The sliding window meets the issue's own targets (measured 0.300 s, 0.91 mm, 0.063 deg).
    EXPECT_LE(init_t_s, 0.5);
    EXPECT_LT(f.max_dev_m, 0.003);
    EXPECT_LT(f.max_yaw_deg, 0.1);
    // --covariance: one row per pose, the 45 values of the 9x9 block's upper triangle, a
    // positive diagonal.
    EXPECT_TRUE(j["covariance"].get<bool>());
    std::istringstream in(readFile(cov));
    std::string line;
    int rows = 0;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#' || line.rfind("timestamp_s", 0) == 0) continue;
      std::vector<double> v;
      std::stringstream ss(line);
      for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
      ASSERT_EQ(v.size(), 46u) << line;
      int k = 1;  // P_0_0 first; each row i starts with its diagonal entry
      for (int i = 0; i < 9; ++i) {
        EXPECT_GT(v[k], 0.0) << "row " << rows << " diagonal " << i;
        k += 9 - i;
      }
      ++rows;
    }
    EXPECT_EQ(rows, static_cast<int>(poses.size()));
  }
}

namespace {
// Rewrites imu0/data.csv of an ASL mav0/ folder line by line: `edit(i, line)` returns the text
// that replaces line i (0: the header), "" to drop it.
void editImuRows(const fs::path& mav0,
                 const std::function<std::string(int, const std::string&)>& edit) {
  std::istringstream in(readFile(mav0 / "imu0/data.csv"));
  std::string line, out;
  for (int i = 0; std::getline(in, line); ++i) {
    const std::string e = edit(i, line);
    if (!e.empty()) out += e + "\n";
  }
  writeFile(mav0 / "imu0/data.csv", out);
}
}  // namespace

TEST(RunCli, FaultedRealRecordingsRunOnCountSkipsAndStayStill) {
  // issue 18, item 4: copies of the standing recording with faults. Each run exits 0, counts what
  // it skipped and keeps the pose within 3 mm of its first (the clean run: 0.91 mm).
  QUADVIO_REQUIRE_DATA(microDataset());
  const fs::path root = scratchDir("faulted");
  const fs::path src = fs::path(microDataset()) / "mav0";
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(src / "cam0/data")) {
    names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  ASSERT_EQ(names.size(), 95u);
  struct Fault {
    const char* name;
    std::function<void(const fs::path&)> apply;  // on the copy's mav0/
    const char* counter;                         // stats key that must count it ("" none)
    int count;
  };
  GrayImage black;
  black.width = 752;
  black.height = 480;
  black.pixels = std::make_shared<std::vector<std::uint8_t>>(752 * 480, 0);
  const std::vector<Fault> faults = {
      {"frames_removed",
       [&](const fs::path& m) {
         for (int k = 30; k < 35; ++k) {
           fs::remove(m / "cam0/data" / names[k]);
           fs::remove(m / "cam1/data" / names[k]);
         }
       },
       "images_missing", 14},  // 5 pairs (10 images) and the recording's own 4
      {"black_frame",
       [&](const fs::path& m) {
         for (const char* cam : {"cam0", "cam1"}) {
           writePngGray((m / cam / "data" / names[40]).string(), black);
         }
       },
       "", 0},
      {"corrupted_png",
       [&](const fs::path& m) {
         const fs::path img = m / "cam0/data" / names[50];
         writeFile(img, readFile(img).substr(0, 3000));  // header intact, pixels cut
       },
       "frames_unreadable", 1},
      {"imu_gap",
       [&](const fs::path& m) {
         // 0.3 s without IMU: rows 350-409 (0 is the header) dropped.
         editImuRows(m, [](int i, const std::string& l) { return i < 350 || i >= 410 ? l : ""; });
       },
       "imu_gaps", 1},
      {"imu_rows_duplicated",
       [&](const fs::path& m) {
         editImuRows(m, [](int i, const std::string& l) {
           return i > 0 && i % 50 == 0 ? l + "\n" + l : l;  // every 50th row written twice
         });
       },
       "rows_duplicate", 582},
  };
  for (const Fault& fault : faults) {
    SCOPED_TRACE(fault.name);
    const fs::path copy = root / fault.name;
    fs::copy(src.parent_path(), copy, fs::copy_options::recursive);
    for (auto& e : fs::recursive_directory_iterator(copy)) {
      fs::permissions(e.path(), fs::perms::owner_write, fs::perm_options::add);
    }
    fault.apply(copy / "mav0");
    const fs::path traj = root / (std::string(fault.name) + ".tum");
    const fs::path stats = root / (std::string(fault.name) + ".json");
    const CliResult r = runCli("run --dataset " + copy.string() + " -q --out " + traj.string() +
                               " --stats " + stats.string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto j = readJson(stats);
    if (std::string(fault.counter) == "frames_unreadable") {
      EXPECT_EQ(j["frames_unreadable"].get<int>(), fault.count);
    } else if (*fault.counter) {
      EXPECT_EQ(j["dataset"][fault.counter].get<int>(), fault.count) << j["dataset"].dump();
    }
    const StillFigures f = stillFigures(readTum(traj.string()));
    std::printf("[ figures ] run on euroc_v1_01_micro with %s: max deviation %.3f mm\n", fault.name,
                f.max_dev_m * 1e3);
    EXPECT_LT(f.max_dev_m, 3e-3);
  }
}

TEST(RunCli, OfflineRunsAreDeterministic) {
  QUADVIO_REQUIRE_DATA(microDataset());
  const fs::path ds = smallCopy("det", 20);
  const fs::path dir = scratchDir("out");
  for (const char* name : {"a.tum", "b.tum"}) {
    const CliResult r = runCli("run -q --dataset " + ds.string() + " --estimator kalman --out " +
                               (dir / name).string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  const std::string a = readFile(dir / "a.tum");
  EXPECT_GT(std::count(a.begin(), a.end(), '\n'), 10);
  EXPECT_EQ(a, readFile(dir / "b.tum"));
  // Each of the 20 pairs processed, dropped or waiting for the IMU; a pose per processed one.
  const auto expectEveryPairAccounted = [](const nlohmann::json& stats, const fs::path& tum) {
    EXPECT_EQ(stats["frames"].get<int>() + stats["frames_dropped"].get<int>() +
                  stats["frames_waiting_for_imu"].get<int>(),
              20)
        << stats.dump(2);
    EXPECT_EQ(static_cast<int>(readTum(tum.string()).size()), stats["frames"].get<int>());
  };
  // Paced to the recording's clock: every frame is processed, dropped or waiting for the IMU
  // (how many are dropped depends on the machine, so it is printed, not asserted).
  const CliResult rt =
      runCli("run -q --realtime --dataset " + ds.string() + " --estimator vo --out " +
             (dir / "rt.tum").string() + " --stats " + (dir / "rt.json").string());
  ASSERT_EQ(rt.exit_code, 0) << rt.output;
  const auto j = readJson(dir / "rt.json");
  expectEveryPairAccounted(j, dir / "rt.tum");
  std::printf(
      "[ figures ] --realtime on 20 pairs: %d processed, %d dropped, realtime factor %.2f\n",
      j["frames"].get<int>(), j["frames_dropped"].get<int>(), j["realtime_factor"].get<double>());
  // A pace no machine keeps: 1000 x real time leaves 50 us per 20 Hz frame, less than decoding
  // one 752x480 image takes, so frames must be dropped, counted and left out of the trajectory.
  const CliResult fast = runCli("run -q --realtime --realtime-speed 1000 --dataset " + ds.string() +
                                " --estimator vo --out " + (dir / "fast.tum").string() +
                                " --stats " + (dir / "fast.json").string());
  ASSERT_EQ(fast.exit_code, 0) << fast.output;
  const auto f = readJson(dir / "fast.json");
  EXPECT_GT(f["frames_dropped"].get<int>(), 0) << f.dump(2);
  expectEveryPairAccounted(f, dir / "fast.tum");
  std::printf(
      "[ figures ] --realtime --realtime-speed 1000 on 20 pairs: %d processed, %d dropped\n",
      f["frames"].get<int>(), f["frames_dropped"].get<int>());
  const CliResult bad = runCli("run -q --realtime-speed 2 --dataset " + ds.string() + " --out " +
                               (dir / "x.tum").string());
  EXPECT_NE(bad.exit_code, 0);  // --realtime-speed needs --realtime
  EXPECT_EQ(bad.signal, 0);
}

TEST(RunCli, PipelineThreadsGiveTheSameOutput) {
  // issue 22: --threads 2 and 3 run the stages side by side, each in frame order, so trajectory,
  // covariances and every non-timing statistic equal the one-thread run's, with a frame that
  // does not decode and the frames waiting for the IMU at the start included.
  QUADVIO_REQUIRE_DATA(microDataset());
  const fs::path ds = smallCopy("threads", 40);
  {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(ds / "mav0/cam0/data"))
      names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    ASSERT_GT(names.size(), 20u);
    const fs::path img = ds / "mav0/cam0/data" / names[20];
    writeFile(img, readFile(img).substr(0, 3000));  // header intact, pixels cut
  }
  const fs::path dir = scratchDir("threads_out");
  nlohmann::json first_stats;
  std::string first_tum, first_cov;
  for (const int threads : {1, 2, 3}) {
    SCOPED_TRACE(threads);
    const std::string n = std::to_string(threads);
    const CliResult r =
        runCli("run -q --dataset " + ds.string() + " --threads " + n + " --out " +
               (dir / (n + ".tum")).string() + " --covariance " + (dir / (n + ".csv")).string() +
               " --stats " + (dir / (n + ".json")).string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    nlohmann::json j = readJson(dir / (n + ".json"));
    EXPECT_EQ(j["threads"], threads);
    EXPECT_EQ(j["frames_unreadable"], 1) << j.dump(2);
    EXPECT_GT(j["poses"].get<int>(), 20) << j.dump(2);
    // Timings differ from run to run; everything else must not.
    for (const char* k : {"wall_s", "realtime_factor", "frontend_ms", "backend_ms", "decode_ms",
                          "backend_stage_ms", "threads"})
      j.erase(k);
    const std::string tum = readFile(dir / (n + ".tum")), cov = readFile(dir / (n + ".csv"));
    if (threads == 1) {
      first_stats = j;
      first_tum = tum;
      first_cov = cov;
      continue;
    }
    EXPECT_EQ(tum, first_tum);
    EXPECT_EQ(cov, first_cov);
    EXPECT_EQ(j, first_stats) << j.dump(2) << "\n" << first_stats.dump(2);
  }
  // Realtime pacing drops frames by the wall clock: one thread only.
  const CliResult rt = runCli("run -q --realtime --threads 2 --dataset " + ds.string() + " --out " +
                              (dir / "rt.tum").string());
  EXPECT_NE(rt.exit_code, 0);
  EXPECT_EQ(rt.signal, 0);
  EXPECT_NE(rt.output.find("--realtime"), std::string::npos) << rt.output;
}

TEST(RunCli, BadDatasetsEndInAMessageOrACountedDegradation) {
  QUADVIO_REQUIRE_DATA(microDataset());
  const fs::path out = scratchDir("out");
  const std::string tum = (out / "t.tum").string(), stats = (out / "s.json").string();
  {  // No cam1.
    const fs::path ds = smallCopy("nocam1", 4);
    fs::remove_all(ds / "mav0" / "cam1");
    const CliResult r = runCli("run --dataset " + ds.string() + " --out " + tum);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_EQ(r.signal, 0);
    EXPECT_NE(r.output.find("no cam1 folder"), std::string::npos) << r.output;
  }
  {  // Images missing mid-way: counted by the reader, the run goes on across the gap.
    const fs::path ds = smallCopy("missing", 20);
    for (int line : {8, 9, 10}) {
      const std::string row = lineOf(ds / "mav0" / "cam0" / "data.csv", line);
      fs::remove(ds / "mav0" / "cam0" / "data" / row.substr(row.find(',') + 1));
    }
    const CliResult r = runCli("run --dataset " + ds.string() + " --estimator vo --out " + tum +
                               " --stats " + stats);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(r.signal, 0);
    const auto j = readJson(stats);
    EXPECT_EQ(j["dataset"]["images_missing"], 3);
    EXPECT_EQ(j["frames_total"], 17);
    EXPECT_EQ(j["frames"].get<int>() + j["frames_waiting_for_imu"].get<int>(), 17);
    EXPECT_EQ(j["status_counts"]["lost"], 0) << j.dump(2);
    // 3 frames (0.15 s) bridged: the VO measures the motion across the gap.
    const double dev_m = stillFigures(readTum(tum)).max_dev_m;
    std::printf("[ figures ] vo across 3 missing images: max deviation %.2f mm\n", dev_m * 1e3);
    EXPECT_LT(dev_m, 0.010);
  }
  {  // A 2 s IMU gap: listed and counted; every frame still gets a pose.
    const fs::path ds = smallCopy("imugap", 60);
    cutImu(ds, 0.5, 2.5);
    const CliResult r = runCli("run --dataset " + ds.string() + " --estimator kalman --out " + tum +
                               " --stats " + stats);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(r.signal, 0);
    const auto j = readJson(stats);
    EXPECT_EQ(j["dataset"]["imu_gaps"], 1);
    EXPECT_EQ(static_cast<int>(readTum(tum).size()), j["frames"].get<int>());
    std::printf("[ figures ] kalman across a 2 s IMU gap: max deviation %.2f mm, status %s\n",
                stillFigures(readTum(tum)).max_dev_m * 1e3, j["status_counts"].dump().c_str());
  }
  {  // Ground truth in the wrong format (5 columns): the reader stops naming file and line.
    const fs::path ds = smallCopy("badgt", 4);
    fs::create_directories(ds / "mav0" / "state_groundtruth_estimate0");
    writeFile(ds / "mav0" / "state_groundtruth_estimate0" / "data.csv",
              "#t,a,b,c,d\n1403715273262142976,1,2,3,4\n1403715273267142976,1,2,3,4\n");
    const CliResult r = runCli("run --dataset " + ds.string() + " --out " + tum);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_EQ(r.signal, 0);
    EXPECT_NE(r.output.find("state_groundtruth_estimate0/data.csv:2"), std::string::npos)
        << r.output;
  }
  {  // Unknown estimator, missing dataset.
    const CliResult r =
        runCli("run --dataset " + microDataset() + " --estimator nope --out " + tum);
    EXPECT_NE(r.exit_code, 0);
    EXPECT_EQ(r.signal, 0);
    EXPECT_NE(r.output.find("estimator 'nope': expected one of sliding_window"), std::string::npos)
        << r.output;
    const CliResult m = runCli("run --dataset /no/such/dir --out " + tum);
    EXPECT_EQ(m.exit_code, 2) << m.output;
  }
}

TEST(EvalCli, JsonKeysAndAKnownTransform) {
  const fs::path dir = scratchDir("eval");
  std::vector<StampedPose> gt, est;
  const SE3 T_V_W(expSO3(Vec3(0.0, 0.0, 0.8)), Vec3(0.5, -1.0, 0.2));
  for (int i = 0; i < 200; ++i) {
    const double s = 0.05 * i;
    const SE3 T_W_B(expSO3(Vec3(0, 0, 0.2 * s)), Vec3(std::cos(s), std::sin(s), 0.1 * s));
    gt.push_back({fromSeconds(10.0 + 0.05 * i), T_W_B});
    est.push_back({fromSeconds(10.0 + 0.05 * i + 0.004), T_V_W * T_W_B});
  }
  writeTum((dir / "gt.tum").string(), gt);
  writeTum((dir / "est.tum").string(), est);
  const CliResult r = runCli("eval --gt " + (dir / "gt.tum").string() + " --est " +
                             (dir / "est.tum").string() + " --align posyaw --json " +
                             (dir / "e.json").string() + " --plot " + (dir / "plots").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = readJson(dir / "e.json");
  for (const char* k :
       {"pairs", "ate_rmse_m", "ate_mean_m", "ate_median_m", "ate_max_m", "rot_rmse_deg", "rpe"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_EQ(j["pairs"], 200);
  EXPECT_LT(j["ate_max_m"].get<double>(), 1e-6);
  EXPECT_LT(j["rot_rmse_deg"].get<double>(), 1e-4);
  ASSERT_EQ(j["rpe"].size(), 5u);
  for (const auto& e : j["rpe"]) {
    EXPECT_TRUE(e.contains("length_m") && e.contains("trans_pct") && e.contains("rot_deg_per_m"));
    EXPECT_LT(e["trans_pct"].get<double>(), 1e-4);
  }
  EXPECT_GT(fs::file_size(dir / "plots" / "top_view.png"), 1000u);
  EXPECT_GT(fs::file_size(dir / "plots" / "error_over_time.png"), 1000u);
  // Without alignment the offset is the error.
  const CliResult none =
      runCli("eval --gt " + (dir / "gt.tum").string() + " --est " + (dir / "est.tum").string() +
             " --align none --json " + (dir / "n.json").string());
  ASSERT_EQ(none.exit_code, 0) << none.output;
  EXPECT_GT(readJson(dir / "n.json")["ate_mean_m"].get<double>(), 0.5);
}

TEST(EvalCli, BadInputsGiveClearMessages) {
  const fs::path dir = scratchDir("evalbad");
  std::vector<StampedPose> gt;
  for (int i = 0; i < 10; ++i) gt.push_back({fromSeconds(i), SE3()});
  writeTum((dir / "gt.tum").string(), gt);
  for (auto& p : gt) p.t_ns += fromSeconds(500.0);
  writeTum((dir / "late.tum").string(), gt);
  writeFile(dir / "wrong.csv", "#t,a,b\n1,2,3\n2,3,4\n");
  const std::string g = (dir / "gt.tum").string();
  const CliResult wrong = runCli("eval --gt " + (dir / "wrong.csv").string() + " --est " + g);
  EXPECT_EQ(wrong.exit_code, 2) << wrong.output;
  EXPECT_NE(wrong.output.find("wrong.csv:2"), std::string::npos) << wrong.output;
  const CliResult late = runCli("eval --gt " + g + " --est " + (dir / "late.tum").string());
  EXPECT_EQ(late.exit_code, 2) << late.output;
  EXPECT_NE(late.output.find("no estimated pose is within 0.02"), std::string::npos) << late.output;
  const CliResult missing = runCli("eval --gt " + g + " --est " + (dir / "nope.tum").string());
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_NE(missing.output.find("nope.tum"), std::string::npos) << missing.output;
  const CliResult mode = runCli("eval --gt " + g + " --est " + g + " --align affine");
  EXPECT_NE(mode.exit_code, 0);
  EXPECT_EQ(mode.signal, 0);
}

TEST(RunEvalCli, SimulatedSquareFlightThroughSimRunAndEval) {
  // 10 s of the square scenario rendered (376x240, 13 Hz) and saved as an ASL folder with ground
  // truth; run with the vo, kalman and sliding_window estimators; eval against the saved ground
  // truth.
  const fs::path dir = scratchDir("square");
  const fs::path ds = dir / "ds";
  const CliResult sim = runCli(
      "sim --scenario square --mode images --duration 10 -q "
      "--save-dataset " +
      ds.string());
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  for (const std::string est : {"vo", "kalman", "sliding_window"}) {
    SCOPED_TRACE(est);
    const fs::path traj = dir / (est + ".tum"), stats = dir / (est + ".json");
    const CliResult r = runCli("run -q --dataset " + ds.string() + " --estimator " + est +
                               " --out " + traj.string() + " --stats " + stats.string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto j = readJson(stats);
    EXPECT_EQ(j["status_counts"]["lost"], 0) << j.dump(2);
    const fs::path eval = dir / (est + ".eval.json");
    const CliResult e = runCli("eval --gt " + ds.string() + " --est " + traj.string() +
                               " --align se3 --json " + eval.string());
    ASSERT_EQ(e.exit_code, 0) << e.output;
    const auto ej = readJson(eval);
    EXPECT_EQ(ej["pairs"].get<int>(), j["poses"].get<int>());
    std::printf(
        "[ figures ] square 10 s, %s: %d pairs, ATE rmse %.4f m, max %.4f m, rotation "
        "rmse %.3f deg, ground truth %.3f m long, realtime factor %.2f\n",
        est.c_str(), ej["pairs"].get<int>(), ej["ate_rmse_m"].get<double>(),
        ej["ate_max_m"].get<double>(), ej["rot_rmse_deg"].get<double>(),
        ej["gt_length_m"].get<double>(), j["realtime_factor"].get<double>());
    // Measured 1.9 mm (vo), 10.6 mm (kalman) and 1.4 mm (sliding_window) over this 0.87 m
    // flight (2026-12-16); a broken frame, time base or alignment gives decimetres.
    EXPECT_LT(ej["ate_rmse_m"].get<double>(), 0.03);
    // The square takes off at t = 0: the sliding window's static start cannot happen, its moving
    // start initialises in flight after 1.5 s (0.51 m of ground truth left of 0.87 m).
    EXPECT_GT(ej["gt_length_m"].get<double>(), est == "sliding_window" ? 0.45 : 0.5);
  }
}

TEST(EvalCli, ReadsEurocGroundTruthFromAFolderAndACsv) {
  QUADVIO_REQUIRE_DATA(imuGtDataset());
  // The recording's 17-column ground truth against itself (folder form vs file form): every pose
  // pairs and every error is zero.
  const fs::path dir = scratchDir("euroc");
  const std::string csv = imuGtDataset() + "/mav0/state_groundtruth_estimate0/data.csv";
  const CliResult r = runCli("eval --gt " + imuGtDataset() + " --est " + csv + " --json " +
                             (dir / "e.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = readJson(dir / "e.json");
  EXPECT_EQ(j["pairs"], 3340);
  EXPECT_LT(j["ate_max_m"].get<double>(), 1e-9);
  EXPECT_LT(j["rot_rmse_deg"].get<double>(), 1e-6);
  EXPECT_GT(j["gt_length_m"].get<double>(), 1.0);
}
