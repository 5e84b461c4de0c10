#pragma once
// The estimator stack of the closed loop on the loop's thread (threads = 1) or on its own
// (threads = 2: `sim` and `compare --threads`). On its own thread the stack takes the
// measurements in the order the simulator produced them, and the loop waits for it only when it
// needs an estimate: a camera frame's estimate reaches the controller `latency` after the frame
// (ClosedLoopOptions::estimate_latency_ns), and the stack releases a frame once an IMU sample at
// or after its time has arrived (EstimatorStack). So before the controller reads the estimates
// due by t, the runner waits until the stack has handled every measurement up to the one that
// released the last frame due by t; what the controller sees, and so the whole flight, is the
// one-thread run's, bit for bit (test SimCli.ThreadsGiveTheSameFlight). While it waits for
// nothing, rendering and physics go on beside the frontend and the estimator.
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "estimator_stack.hpp"

namespace quadvio::apps {

class StackRunner {
 public:
  StackRunner(EstimatorStack* stack, int threads, Duration latency_ns);
  ~StackRunner();
  StackRunner(const StackRunner&) = delete;
  StackRunner& operator=(const StackRunner&) = delete;

  EstimatorStack& stack() { return *stack_; }
  void addImu(const ImuSample& s);
  void addAttitude(const AttitudeSample& s);
  void addRange(const RangeSample& r);
  void addTracks(const FrameTracks& tracks, const StateEstimate& truth);
  void addImages(const StereoFrame& frame, const StateEstimate& truth);
  void addDownward(const DownwardFrame& frame, const StateEstimate& truth);

  /// The estimates the stack has finished, in the order it finished them, with every estimate
  /// due by `due_ns` among them (waits for the stack's thread if needed). Rethrows the stack's
  /// exception.
  std::vector<FrameEstimate> takeReady(Timestamp due_ns);
  /// Waits for every measurement given so far and stops the thread (then the stack's figures
  /// may be read); the estimates it finished are those of takeReady. Rethrows.
  std::vector<FrameEstimate> finish();

 private:
  using Job = std::function<void(EstimatorStack&)>;
  void submit(Job job);
  void frameSubmitted(Timestamp t_ns);
  void work();
  void stopWorker();
  void rethrow();

  EstimatorStack* stack_;
  bool threaded_;
  Duration latency_ns_;
  // The loop's thread only: submission count, the stack's release horizon, and the camera
  // frames not yet due with the submission that released them (once known).
  std::uint64_t submitted_ = 0;
  Timestamp horizon_ns_ = std::numeric_limits<Timestamp>::min();
  struct Frame {
    Timestamp t_ns;
    std::optional<std::uint64_t> released_by;
  };
  std::deque<Frame> frames_;
  std::uint64_t needed_ = 0;  // submissions the stack must have handled for what is due
  // Shared with the stack's thread.
  std::mutex mutex_;
  std::condition_variable wake_worker_, wake_loop_;
  std::deque<Job> jobs_;
  std::vector<FrameEstimate> done_;
  std::uint64_t handled_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
  std::thread worker_;
};

}  // namespace quadvio::apps
