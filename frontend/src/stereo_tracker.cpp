#include "quadvio/frontend/stereo_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <set>
#include <sstream>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::frontend {

TrackerOptions TrackerOptions::fromConfig(const ConfigNode& n) {
  n.requireOnlyKeys({"detector", "min_tracked", "lk_window_px", "lk_pyramid_levels",
                     "lk_backward_pyramid_levels", "lk_stereo_prior_levels", "lk_predicted_levels",
                     "temporal_retry_below", "stereo_retry_every", "lk_max_iterations",
                     "lk_epsilon_px", "lk_min_eigen_threshold", "forward_backward_px",
                     "epipolar_threshold_px", "stereo_photometric_normalisation",
                     "min_features_usable", "max_bridged_frames", "reference_refine_max_px",
                     "reference_max_shift_px"});
  const TrackerOptions d;
  TrackerOptions o;
  if (n.has("detector")) o.detector = DetectorOptions::fromConfig(n.child("detector"));
  o.min_tracked = static_cast<int>(n.getIntOr("min_tracked", d.min_tracked, 0, 100000));
  o.lk_window_px = static_cast<int>(n.getIntOr("lk_window_px", d.lk_window_px, 5, 101));
  o.lk_pyramid_levels =
      static_cast<int>(n.getIntOr("lk_pyramid_levels", d.lk_pyramid_levels, 0, 8));
  o.lk_backward_pyramid_levels = static_cast<int>(n.getIntOr(
      "lk_backward_pyramid_levels", d.lk_backward_pyramid_levels, 0, o.lk_pyramid_levels));
  o.lk_stereo_prior_levels = static_cast<int>(
      n.getIntOr("lk_stereo_prior_levels", d.lk_stereo_prior_levels, 0, o.lk_pyramid_levels));
  o.lk_predicted_levels = static_cast<int>(
      n.getIntOr("lk_predicted_levels", d.lk_predicted_levels, 0, o.lk_pyramid_levels));
  o.temporal_retry_below = n.getDoubleOr("temporal_retry_below", d.temporal_retry_below, 0.0, 1.0);
  o.stereo_retry_every =
      static_cast<int>(n.getIntOr("stereo_retry_every", d.stereo_retry_every, 1, 1000));
  o.lk_max_iterations =
      static_cast<int>(n.getIntOr("lk_max_iterations", d.lk_max_iterations, 1, 1000));
  o.lk_epsilon_px = n.getDoubleOr("lk_epsilon_px", d.lk_epsilon_px, 1e-6, 10.0);
  o.lk_min_eigen_threshold =
      n.getDoubleOr("lk_min_eigen_threshold", d.lk_min_eigen_threshold, 0.0, 1.0);
  o.forward_backward_px = n.getDoubleOr("forward_backward_px", d.forward_backward_px, 1e-3, 100.0);
  o.epipolar_threshold_px =
      n.getDoubleOr("epipolar_threshold_px", d.epipolar_threshold_px, 1e-3, 100.0);
  o.stereo_photometric_normalisation =
      n.getBoolOr("stereo_photometric_normalisation", d.stereo_photometric_normalisation);
  o.min_features_usable =
      static_cast<int>(n.getIntOr("min_features_usable", d.min_features_usable, 3, 100000));
  o.max_bridged_frames =
      static_cast<int>(n.getIntOr("max_bridged_frames", d.max_bridged_frames, 0, 1000));
  o.reference_refine_max_px =
      n.getDoubleOr("reference_refine_max_px", d.reference_refine_max_px, 0.0, 100.0);
  o.reference_max_shift_px =
      n.getDoubleOr("reference_max_shift_px", d.reference_max_shift_px, 0.0, 10000.0);
  return o;
}

std::ostream& operator<<(std::ostream& os, const TrackerOptions& o) {
  return os << "tracker:\n  " << o.detector << "\n  min_tracked: " << o.min_tracked
            << "\n  lk_window_px: " << o.lk_window_px
            << "\n  lk_pyramid_levels: " << o.lk_pyramid_levels
            << "\n  lk_backward_pyramid_levels: " << o.lk_backward_pyramid_levels
            << "\n  lk_stereo_prior_levels: " << o.lk_stereo_prior_levels
            << "\n  lk_predicted_levels: " << o.lk_predicted_levels
            << "\n  temporal_retry_below: " << o.temporal_retry_below
            << "\n  stereo_retry_every: " << o.stereo_retry_every
            << "\n  lk_max_iterations: " << o.lk_max_iterations
            << "\n  lk_epsilon_px: " << o.lk_epsilon_px
            << "\n  lk_min_eigen_threshold: " << o.lk_min_eigen_threshold
            << "\n  forward_backward_px: " << o.forward_backward_px
            << "\n  epipolar_threshold_px: " << o.epipolar_threshold_px
            << "\n  stereo_photometric_normalisation: "
            << (o.stereo_photometric_normalisation ? "true" : "false")
            << "\n  min_features_usable: " << o.min_features_usable
            << "\n  max_bridged_frames: " << o.max_bridged_frames
            << "\n  reference_refine_max_px: " << o.reference_refine_max_px
            << "\n  reference_max_shift_px: " << o.reference_max_shift_px << "\n";
}

const char* toString(TrackerStats::Status s) {
  switch (s) {
    case TrackerStats::Status::kOk:
      return "ok";
    case TrackerStats::Status::kNoStereo:
      return "no_stereo";
    case TrackerStats::Status::kUnusable:
      return "unusable";
  }
  return "?";
}

cv::Mat wrapGrayImage(const GrayImage& image) {
  if (image.empty()) return cv::Mat();
  const size_t needed = static_cast<size_t>(image.width) * static_cast<size_t>(image.height);
  if (image.pixels->size() < needed) {
    std::ostringstream m;
    m << "wrapGrayImage: " << image.width << "x" << image.height << " image needs " << needed
      << " bytes, buffer holds " << image.pixels->size();
    throw Error(m.str());
  }
  // cv::Mat has no read-only header; the const_cast is safe because the frontend never writes
  // into input images.
  return cv::Mat(image.height, image.width, CV_8UC1,
                 const_cast<std::uint8_t*>(image.pixels->data()));
}

namespace {

// (5.23) E = [t]x R for x1^T E x0 = 0, with T_C1_C0 mapping left-camera points into the right one.
Mat3 essentialC1C0(const calib::StereoRig& rig) {
  const SE3 T_C1_C0 = rig.T_C0_C1.inverse();
  return hat(T_C1_C0.translation()) * T_C1_C0.rotationMatrix();
}

std::optional<double> epipolarDistancePx(const calib::StereoRig& rig, const Mat3& E,
                                         const Eigen::Vector2d& left_px,
                                         const Eigen::Vector2d& right_px) {
  const auto x0 = rig.cam0.unproject(left_px);
  const auto x1 = rig.cam1.unproject(right_px);
  if (!x0 || !x1) return std::nullopt;
  const Vec3 l = E * *x0;  // epipolar line in cam1's normalised plane, (7.1) with S in pixels
  // The line a x + b y + c = 0 in normalised coordinates is (a/fx) u + (b/fy) v + c' = 0 in
  // pixels, with the same residual; dividing by the pixel normal's length gives pixels.
  const double norm_px = std::hypot(l.x() / rig.cam1.fx, l.y() / rig.cam1.fy);
  if (!(norm_px > 0.0)) return std::nullopt;
  const double d = std::abs(x1->dot(l)) / norm_px;
  if (!std::isfinite(d)) return std::nullopt;
  return d;
}

bool inside(const cv::Point2f& p, const cv::Size& s, float border) {
  return std::isfinite(p.x) && std::isfinite(p.y) && p.x >= border && p.y >= border &&
         p.x <= s.width - 1 - border && p.y <= s.height - 1 - border;
}

}  // namespace

std::optional<double> epipolarErrorPx(const calib::StereoRig& rig, const Eigen::Vector2d& left_px,
                                      const Eigen::Vector2d& right_px) {
  return epipolarDistancePx(rig, essentialC1C0(rig), left_px, right_px);
}

StereoTracker::StereoTracker(const calib::StereoRig& rig, const TrackerOptions& options)
    : rig_(rig), options_(options), E_C1_C0_(essentialC1C0(rig)) {
  if (rig.cam0.width <= 0 || rig.cam0.height <= 0 || rig.cam1.width <= 0 || rig.cam1.height <= 0) {
    throw Error("StereoTracker: the rig's cameras need an image size (width, height)");
  }
}

void StereoTracker::reset() {
  prev_tracks_.clear();
  ref_pyramids_.clear();
  prev_pyramid_.clear();
  have_prev_ = false;
  bridged_ = 0;
}

cv::Point2f StereoTracker::stereoGuess(const cv::Point2f& left) const {
  // Where a point at infinity would appear in the right image: rotate the left bearing by R_C1_C0.
  const auto b0 = rig_.cam0.unproject(Eigen::Vector2d(left.x, left.y));
  if (!b0) return left;
  const Vec3 b1 = rig_.T_C0_C1.quaternion().conjugate() * *b0;
  if (b1.z() <= 0.0) return left;
  const Eigen::Vector2d px = rig_.cam1.project(b1);
  if (!px.allFinite()) return left;
  return cv::Point2f(static_cast<float>(px.x()), static_cast<float>(px.y()));
}

cv::Point2f StereoTracker::rotated(const cv::Point2f& left, const Mat3& R_Ccur_Cprev) const {
  const auto b = rig_.cam0.unproject(Eigen::Vector2d(left.x, left.y));
  if (!b) return left;
  const Vec3 c = R_Ccur_Cprev * *b;
  if (c.z() <= 0.0) return left;
  const Eigen::Vector2d px = rig_.cam0.project(c);
  if (!px.allFinite()) return left;
  return cv::Point2f(static_cast<float>(px.x()), static_cast<float>(px.y()));
}

void StereoTracker::trackTemporal(std::vector<Track>* out, const std::optional<Quat>& q_Bprev_B) {
  out->clear();
  if (!have_prev_ || prev_tracks_.empty()) return;
  p0_.clear();
  for (const Track& t : prev_tracks_) p0_.push_back(t.left);
  const cv::Size win(options_.lk_window_px, options_.lk_window_px);
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                              options_.lk_max_iterations, options_.lk_epsilon_px);
  const cv::Size size(rig_.cam0.width, rig_.cam0.height);
  const double fb2 = options_.forward_backward_px * options_.forward_backward_px;
  // (5.47)-(5.48) on the pyramid, previous left -> current left, then back from where it landed
  // (starting at the origin: a right answer converges at once, so no coarse levels are needed).
  // good[i]: 0 LK failed or left the image, 1 failed the round trip, 2 kept.
  std::vector<uchar> good;
  auto track = [&](const std::vector<size_t>& idx, bool use_initial, int levels) {
    std::vector<cv::Point2f> from(idx.size()), to(idx.size()), back(idx.size());
    for (size_t j = 0; j < idx.size(); ++j) {
      from[j] = p0_[idx[j]];
      to[j] = p1_[idx[j]];
    }
    cv::calcOpticalFlowPyrLK(prev_pyramid_, pyramid_, from, to, st_fwd_, err_, win, levels, crit,
                             use_initial ? cv::OPTFLOW_USE_INITIAL_FLOW : 0,
                             options_.lk_min_eigen_threshold);
    back = from;
    cv::calcOpticalFlowPyrLK(pyramid_, prev_pyramid_, to, back, st_bwd_, err_, win,
                             options_.lk_backward_pyramid_levels, crit,
                             cv::OPTFLOW_USE_INITIAL_FLOW, options_.lk_min_eigen_threshold);
    size_t kept = 0;
    for (size_t j = 0; j < idx.size(); ++j) {
      p1_[idx[j]] = to[j];
      const cv::Point2f d = back[j] - from[j];
      good[idx[j]] = !st_fwd_[j] || !inside(to[j], size, 1.0f) ? 0
                     : st_bwd_[j] && d.dot(d) <= fb2           ? 2
                                                               : 1;
      kept += good[idx[j]] == 2 ? 1 : 0;
    }
    return kept;
  };
  std::vector<size_t> all(p0_.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  good.assign(p0_.size(), 0);
  p1_ = p0_;
  size_t kept = 0;
  // The gyro's rotation is since the previous call: with bridged (unusable) frames between, the
  // previous pyramid is older than that.
  if (q_Bprev_B && bridged_ == 0 && options_.lk_predicted_levels < options_.lk_pyramid_levels) {
    // (5.43)'s rotational flow, for the whole rotation between the frames: a bearing f in the
    // previous camera is R_Ccur_Cprev f in the current one.
    const Mat3 R_B_C = rig_.T_B_C0.rotationMatrix();
    const Mat3 R_Ccur_Cprev = R_B_C.transpose() * q_Bprev_B->conjugate().toRotationMatrix() * R_B_C;
    for (size_t i = 0; i < p0_.size(); ++i) p1_[i] = rotated(p0_[i], R_Ccur_Cprev);
    const std::vector<cv::Point2f> predicted = p1_;
    kept = track(all, true, options_.lk_predicted_levels);
    std::vector<size_t> lost;
    for (size_t i = 0; i < all.size(); ++i) {
      if (good[i] == 2) continue;
      lost.push_back(i);
      p1_[i] = predicted[i];
    }
    if (!lost.empty()) kept += track(lost, true, options_.lk_pyramid_levels);
    stats_.temporal_predicted = static_cast<int>(all.size());
    stats_.temporal_predicted_retried = static_cast<int>(lost.size());
  } else {
    kept = track(all, false, options_.lk_pyramid_levels);
  }
  if (static_cast<double>(kept) < options_.temporal_retry_below * static_cast<double>(all.size())) {
    // Most tracks lost at once: the image moved further than the pyramid reaches, or LK settled
    // on the wrong minimum (a quad-rotor tilting hard). Second chance for the lost ones: start
    // from the global shift between the two images, by phase correlation on a coarse level.
    const int level = std::min(options_.lk_pyramid_levels, 2);
    const size_t k = 2 * static_cast<size_t>(level);  // images and derivatives interleave
    if (k < prev_pyramid_.size() && k < pyramid_.size()) {
      cv::Mat a, b, hann;
      prev_pyramid_[k].convertTo(a, CV_32F);
      pyramid_[k].convertTo(b, CV_32F);
      cv::createHanningWindow(hann, a.size(), CV_32F);
      const cv::Point2d shift = cv::phaseCorrelate(a, b, hann) * static_cast<double>(1 << level);
      const cv::Point2f s(static_cast<float>(shift.x), static_cast<float>(shift.y));
      std::vector<size_t> lost;
      for (size_t i = 0; i < all.size(); ++i) {
        if (good[i] == 2) continue;
        lost.push_back(i);
        p1_[i] = p0_[i] + s;
      }
      track(lost, true, options_.lk_pyramid_levels);
      stats_.temporal_retried = static_cast<int>(lost.size());
    }
  }
  out->reserve(p0_.size());
  for (size_t i = 0; i < p0_.size(); ++i) {
    if (good[i] == 0) continue;
    if (good[i] == 1) {
      ++stats_.rejected_forward_backward;
      continue;
    }
    Track t = prev_tracks_[i];
    if (t.has_right) t.right += p1_[i] - p0_[i];  // the stereo search starts from the old disparity
    t.left = p1_[i];
    t.age += 1 + bridged_;  // frames since detection, bridged unusable frames included
    out->push_back(t);
  }
}

void StereoTracker::detectNew(const cv::Mat& left, std::vector<Track>* tracks) {
  std::vector<cv::Point2f> existing;
  existing.reserve(tracks->size());
  for (const Track& t : *tracks) existing.push_back(t.left);
  for (const cv::Point2f& p : detectQuadrantCorners(left, options_.detector, existing)) {
    tracks->push_back(Track{next_id_++, p, false, p, 0, 0, frame_index_, p});
    ++stats_.detected;
  }
}

void StereoTracker::refineAgainstReference(std::vector<Track>* tracks) {
  const cv::Size win(options_.lk_window_px, options_.lk_window_px);
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                              options_.lk_max_iterations, options_.lk_epsilon_px);
  const float max2 =
      static_cast<float>(options_.reference_refine_max_px * options_.reference_refine_max_px);
  std::map<std::uint64_t, std::vector<size_t>> by_ref;
  const double max_shift = options_.reference_max_shift_px;
  for (size_t i = 0; i < tracks->size(); ++i) {
    Track& t = (*tracks)[i];
    const cv::Point2f s = t.left - t.ref_px;
    // Moved this far from its reference pixel, the view has changed enough to deform the patch
    // (a translation-only LK against it is then biased): this frame becomes the reference.
    if (t.age > 0 && max_shift > 0.0 && s.dot(s) > max_shift * max_shift) {
      t.ref_frame = frame_index_;
      t.ref_px = t.left;
      continue;
    }
    if (t.age > 0 && ref_pyramids_.count(t.ref_frame)) by_ref[t.ref_frame].push_back(i);
  }
  std::vector<cv::Point2f> from, to;
  std::vector<uchar> st;
  std::vector<float> err;
  for (const auto& [frame, idx] : by_ref) {
    from.resize(idx.size());
    to.resize(idx.size());
    for (size_t j = 0; j < idx.size(); ++j) {
      from[j] = (*tracks)[idx[j]].ref_px;
      to[j] = (*tracks)[idx[j]].left;
    }
    cv::calcOpticalFlowPyrLK(ref_pyramids_.at(frame), pyramid_, from, to, st, err, win, 0, crit,
                             cv::OPTFLOW_USE_INITIAL_FLOW, options_.lk_min_eigen_threshold);
    for (size_t j = 0; j < idx.size(); ++j) {
      Track& t = (*tracks)[idx[j]];
      const cv::Point2f d = to[j] - t.left;
      if (st[j] && d.dot(d) <= max2) {
        if (t.has_right) t.right += d;
        t.left = to[j];
      } else {
        // The patch no longer matches its reference (the view changed): this frame becomes it.
        t.ref_frame = frame_index_;
        t.ref_px = t.left;
      }
    }
  }
}

void StereoTracker::matchStereo(const cv::Mat& right, std::vector<Track>* tracks) {
  if (tracks->empty()) return;
  const cv::Size win(options_.lk_window_px, options_.lk_window_px);
  // Into a buffer of our own: convertTo into a header of `right` would write the caller's image.
  const cv::Mat* right_for_lk = &right;
  if (options_.stereo_photometric_normalisation) {
    cv::Scalar mean_l, std_l, mean_r, std_r;
    cv::meanStdDev(pyramid_[0], mean_l, std_l);  // level 0 is the image (its border is outside)
    cv::meanStdDev(right, mean_r, std_r);
    if (std_r[0] > 1.0 && std_l[0] > 1.0) {  // a flat image has nothing to normalise
      const double gain = std_l[0] / std_r[0];
      right.convertTo(right_normalised_, CV_8U, gain, mean_l[0] - gain * mean_r[0]);
      right_for_lk = &right_normalised_;
    }
  }
  // Without derivatives: the right pyramid is LK's target in the forward passes, which needs
  // none, and the template of the backward pass on lk_backward_pyramid_levels only, whose
  // derivatives LK computes itself (the same Scharr filter: the output is byte-identical).
  cv::buildOpticalFlowPyramid(*right_for_lk, right_pyramid_, win, options_.lk_pyramid_levels,
                              false);
  const cv::Size size(rig_.cam1.width, rig_.cam1.height);
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                              options_.lk_max_iterations, options_.lk_epsilon_px);
  // Two forward passes: features matched before start at their old disparity and need few
  // levels; new ones start where a point at infinity would be and use the whole pyramid.
  const int n = static_cast<int>(tracks->size());
  std::vector<int> order;  // indices into tracks: first those with a prior, then the others
  order.reserve(tracks->size());
  for (int i = 0; i < n; ++i)
    if ((*tracks)[i].has_right && inside((*tracks)[i].right, size, 1.0f)) order.push_back(i);
  const size_t n_prior = order.size();
  for (int i = 0; i < n; ++i) {
    Track& t = (*tracks)[i];
    if (t.has_right && inside(t.right, size, 1.0f)) continue;
    if (t.stereo_misses % options_.stereo_retry_every != 0) {  // not this frame
      t.has_right = false;
      ++t.stereo_misses;
      continue;
    }
    order.push_back(i);
  }
  p0_.resize(order.size());
  p1_.resize(order.size());
  for (size_t k = 0; k < order.size(); ++k) {
    const Track& t = (*tracks)[order[k]];
    p0_[k] = t.left;
    p1_[k] = k < n_prior ? t.right : stereoGuess(t.left);
  }
  st_fwd_.assign(order.size(), 0);
  auto forward = [&](size_t begin, size_t end, int levels) {
    if (begin == end) return;
    std::vector<cv::Point2f> from(p0_.begin() + static_cast<long>(begin),
                                  p0_.begin() + static_cast<long>(end));
    std::vector<cv::Point2f> to(p1_.begin() + static_cast<long>(begin),
                                p1_.begin() + static_cast<long>(end));
    std::vector<uchar> st;
    cv::calcOpticalFlowPyrLK(pyramid_, right_pyramid_, from, to, st, err_, win, levels, crit,
                             cv::OPTFLOW_USE_INITIAL_FLOW, options_.lk_min_eigen_threshold);
    std::copy(to.begin(), to.end(), p1_.begin() + static_cast<long>(begin));
    std::copy(st.begin(), st.end(), st_fwd_.begin() + static_cast<long>(begin));
  };
  forward(0, n_prior, std::min(options_.lk_stereo_prior_levels, options_.lk_pyramid_levels));
  // New features start at the point-at-infinity guess moved by the median disparity of this
  // frame's re-matched features: near a wall the disparity (up to ~130 px at 1 m on the book's
  // 376-px rig) is beyond the pyramid's reach from infinity.
  std::vector<float> dx, dy;
  for (size_t k = 0; k < n_prior; ++k) {
    if (!st_fwd_[k] || !inside(p1_[k], size, 1.0f)) continue;
    const cv::Point2f g = stereoGuess(p0_[k]);
    dx.push_back(p1_[k].x - g.x);
    dy.push_back(p1_[k].y - g.y);
  }
  cv::Point2f offset(0.0f, 0.0f);
  if (dx.size() >= 5) {
    std::nth_element(dx.begin(), dx.begin() + static_cast<long>(dx.size() / 2), dx.end());
    std::nth_element(dy.begin(), dy.begin() + static_cast<long>(dy.size() / 2), dy.end());
    offset = cv::Point2f(dx[dx.size() / 2], dy[dy.size() / 2]);
  }
  for (size_t k = n_prior; k < order.size(); ++k) p1_[k] += offset;
  forward(n_prior, order.size(), options_.lk_pyramid_levels);
  back_ = p0_;
  cv::calcOpticalFlowPyrLK(right_pyramid_, pyramid_, p1_, back_, st_bwd_, err_, win,
                           options_.lk_backward_pyramid_levels, crit, cv::OPTFLOW_USE_INITIAL_FLOW,
                           options_.lk_min_eigen_threshold);
  const double fb2 = options_.forward_backward_px * options_.forward_backward_px;
  for (size_t k = 0; k < order.size(); ++k) {
    Track& t = (*tracks)[order[k]];
    t.has_right = false;
    ++t.stereo_misses;  // reset below when matched
    if (!st_fwd_[k] || !inside(p1_[k], size, 1.0f)) continue;
    const cv::Point2f d = back_[k] - p0_[k];
    if (!st_bwd_[k] || !(d.dot(d) <= fb2)) {
      ++stats_.rejected_forward_backward;
      continue;
    }
    // (7.1): the right feature must lie within S pixels of the left one's epipolar line.
    const auto e = epipolarDistancePx(rig_, E_C1_C0_, Eigen::Vector2d(p0_[k].x, p0_[k].y),
                                      Eigen::Vector2d(p1_[k].x, p1_[k].y));
    if (!e || *e > options_.epipolar_threshold_px) {
      ++stats_.rejected_epipolar;
      continue;
    }
    t.has_right = true;
    t.stereo_misses = 0;
    t.right = p1_[k];
    ++stats_.stereo_matched;
  }
}

FrameTracks StereoTracker::process(const StereoFrame& frame) {
  if (have_time_ && frame.t_ns <= prev_t_ns_) {
    throw Error("StereoTracker: frame time " + std::to_string(frame.t_ns) +
                " ns is not after the previous frame's " + std::to_string(prev_t_ns_) + " ns");
  }
  const cv::Mat left = wrapGrayImage(frame.left);
  const cv::Mat right = wrapGrayImage(frame.right);
  auto checkSize = [](const cv::Mat& m, const calib::PinholeRadtan& cam, const char* which) {
    if (!m.empty() && (m.cols != cam.width || m.rows != cam.height)) {
      std::ostringstream s;
      s << "StereoTracker: " << which << " image is " << m.cols << "x" << m.rows
        << ", the rig's camera is " << cam.width << "x" << cam.height;
      throw Error(s.str());
    }
  };
  checkSize(left, rig_.cam0, "left");
  checkSize(right, rig_.cam1, "right");
  have_time_ = true;
  prev_t_ns_ = frame.t_ns;

  ++frame_index_;
  stats_ = TrackerStats{};
  stats_.bridged_frames = bridged_;
  timing_ = FrontendTiming{};
  FrameTracks out;
  out.t_ns = frame.t_ns;

  std::vector<Track> tracks;
  if (!left.empty()) {
    auto t0 = std::chrono::steady_clock::now();
    const cv::Size win(options_.lk_window_px, options_.lk_window_px);
    cv::buildOpticalFlowPyramid(left, pyramid_, win, options_.lk_pyramid_levels, true);
    trackTemporal(&tracks, frame.q_Bprev_B);
    if (options_.reference_refine_max_px > 0.0) refineAgainstReference(&tracks);
    stats_.tracked = static_cast<int>(tracks.size());
    timing_.temporal_track_ms = elapsedMs(t0);
    if (static_cast<int>(tracks.size()) < options_.min_tracked) {
      t0 = std::chrono::steady_clock::now();
      stats_.detection_ran = true;
      detectNew(left, &tracks);
      timing_.detect_ms = elapsedMs(t0);
    }
    if (options_.reference_refine_max_px > 0.0) {
      // This frame's level 0 (with derivatives) is the reference of the tracks born in it; the
      // references no track points at any more go.
      bool born_here = false;
      for (const Track& t : tracks) born_here = born_here || t.ref_frame == frame_index_;
      if (born_here) {
        std::vector<cv::Mat>& ref = ref_pyramids_[frame_index_];
        ref.clear();
        for (size_t k = 0; k < std::min<size_t>(2, pyramid_.size()); ++k) {
          // A deep copy with the pyramid's border (LK reads into it and checks it is there).
          cv::Size whole;
          cv::Point ofs;
          pyramid_[k].locateROI(whole, ofs);
          cv::Mat parent = pyramid_[k];
          parent.adjustROI(ofs.y, whole.height - pyramid_[k].rows - ofs.y, ofs.x,
                           whole.width - pyramid_[k].cols - ofs.x);
          ref.push_back(parent.clone()(cv::Rect(ofs.x, ofs.y, pyramid_[k].cols, pyramid_[k].rows)));
        }
      }
      std::set<std::uint64_t> used;
      for (const Track& t : tracks) used.insert(t.ref_frame);
      for (auto it = ref_pyramids_.begin(); it != ref_pyramids_.end();) {
        it = used.count(it->first) ? std::next(it) : ref_pyramids_.erase(it);
      }
    }
  }
  if (static_cast<int>(tracks.size()) < options_.min_features_usable) {
    // Unusable frame: keep the last good frame as the reference, for a while.
    stats_.status = TrackerStats::Status::kUnusable;
    if (have_prev_ && bridged_ < options_.max_bridged_frames) {
      ++bridged_;
    } else {
      reset();
    }
    return out;
  }
  if (!right.empty()) {
    const auto t0 = std::chrono::steady_clock::now();
    matchStereo(right, &tracks);
    timing_.stereo_match_ms = elapsedMs(t0);
  } else {
    for (Track& t : tracks) t.has_right = false;
  }
  stats_.status = stats_.stereo_matched >= options_.min_features_usable
                      ? TrackerStats::Status::kOk
                      : TrackerStats::Status::kNoStereo;
  out.features.reserve(tracks.size());
  for (const Track& t : tracks) {
    FeatureTrack f;
    f.id = t.id;
    f.left_px = Eigen::Vector2d(t.left.x, t.left.y);
    if (t.has_right) f.right_px = Eigen::Vector2d(t.right.x, t.right.y);
    f.age = t.age;
    out.features.push_back(f);
  }
  prev_tracks_ = std::move(tracks);
  std::swap(prev_pyramid_, pyramid_);  // this frame's pyramid is the next one's previous
  have_prev_ = true;
  bridged_ = 0;
  return out;
}

}  // namespace quadvio::frontend
