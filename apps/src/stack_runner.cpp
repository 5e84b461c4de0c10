#include "stack_runner.hpp"

#include <algorithm>
#include <utility>

namespace quadvio::apps {

StackRunner::StackRunner(EstimatorStack* stack, int threads, Duration latency_ns)
    : stack_(stack), threaded_(threads >= 2), latency_ns_(latency_ns) {
  if (threaded_) worker_ = std::thread([this] { work(); });
}

StackRunner::~StackRunner() {
  stopWorker();
}

// The worker handles what is queued (unless it failed), then returns.
void StackRunner::stopWorker() {
  if (!worker_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_worker_.notify_all();
  worker_.join();
}

void StackRunner::submit(Job job) {
  ++submitted_;
  if (!threaded_) {
    job(*stack_);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_.push_back(std::move(job));
  }
  wake_worker_.notify_one();
}

// Called right after the frame's submission: released by it if an IMU sample at or after its time
// came before (EstimatorStack releases what is older than its horizon, the newest IMU time + 1).
void StackRunner::frameSubmitted(Timestamp t_ns) {
  if (!threaded_) return;
  Frame f{t_ns, std::nullopt};
  if (t_ns < horizon_ns_) f.released_by = submitted_;
  frames_.push_back(f);
}

void StackRunner::addImu(const ImuSample& s) {
  submit([s](EstimatorStack& st) { st.addImu(s); });
  if (!threaded_) return;
  horizon_ns_ = std::max(horizon_ns_, s.t_ns + 1);
  for (auto it = frames_.rbegin(); it != frames_.rend() && !it->released_by; ++it) {
    if (it->t_ns < horizon_ns_) it->released_by = submitted_;
  }
}
void StackRunner::addAttitude(const AttitudeSample& s) {
  submit([s](EstimatorStack& st) { st.addAttitude(s); });
}
void StackRunner::addRange(const RangeSample& r) {
  submit([r](EstimatorStack& st) { st.addRange(r); });
}
void StackRunner::addTracks(const FrameTracks& tracks, const StateEstimate& truth) {
  submit([tracks, truth](EstimatorStack& st) { st.addTracks(tracks, truth); });
  frameSubmitted(tracks.t_ns);
}
void StackRunner::addImages(const StereoFrame& frame, const StateEstimate& truth) {
  submit([frame, truth](EstimatorStack& st) { st.addImages(frame, truth); });
  frameSubmitted(frame.t_ns);
}
void StackRunner::addDownward(const DownwardFrame& frame, const StateEstimate& truth) {
  submit([frame, truth](EstimatorStack& st) { st.addDownward(frame, truth); });
  frameSubmitted(frame.t_ns);
}

std::vector<FrameEstimate> StackRunner::takeReady(Timestamp due_ns) {
  if (!threaded_) return stack_->takeReady();
  // Frames are released in time order: the due ones that are released are at the front.
  while (!frames_.empty() && frames_.front().released_by &&
         frames_.front().t_ns + latency_ns_ <= due_ns) {
    needed_ = std::max(needed_, *frames_.front().released_by);
    frames_.pop_front();
  }
  std::vector<FrameEstimate> out;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    wake_loop_.wait(lock, [&] { return error_ || handled_ >= needed_; });
    out.swap(done_);
  }
  rethrow();
  return out;
}

std::vector<FrameEstimate> StackRunner::finish() {
  if (!threaded_) return stack_->takeReady();
  {
    std::unique_lock<std::mutex> lock(mutex_);
    wake_loop_.wait(lock, [&] { return error_ || handled_ >= submitted_; });
  }
  stopWorker();
  rethrow();
  std::vector<FrameEstimate> out;
  out.swap(done_);
  return out;
}

void StackRunner::rethrow() {
  std::exception_ptr e;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    e = error_;
  }
  if (!e) return;
  stopWorker();
  std::rethrow_exception(e);
}

void StackRunner::work() {
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_worker_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
      if (jobs_.empty() || error_) return;  // stop_ with nothing left, or failed
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    std::vector<FrameEstimate> ready;
    std::exception_ptr failed;
    try {
      job(*stack_);
      ready = stack_->takeReady();
    } catch (...) {
      failed = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (failed) error_ = failed;
      for (FrameEstimate& f : ready) done_.push_back(std::move(f));
      ++handled_;
    }
    wake_loop_.notify_all();
    if (failed) return;
  }
}

}  // namespace quadvio::apps
