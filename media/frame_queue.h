// Frames rendered on several threads, each with its own Renderer (its own
// OSMesa context), and handed back in order on the submitting thread (where
// the video writer lives). One thread renders on the caller's thread, with
// no worker: the single-thread renderer. The renderers' GL calls take turns
// (media/renderer.cc): the workers overlap only the work around them.
#ifndef RTW_MEDIA_FRAME_QUEUE_H_
#define RTW_MEDIA_FRAME_QUEUE_H_

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "rtwin/media/renderer.h"
#include "rtwin/media/video.h"

namespace rtw::media {

using Clock = std::chrono::steady_clock;
// Wall seconds from a to b (the results' timings).
inline double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Threads to render on: 0 means all cores (std::thread::hardware_concurrency).
int RenderThreads(int requested);

class FrameQueue {
 public:
  using MakeRenderer = std::function<std::unique_ptr<Renderer>()>;
  // Renders one frame into the image with the thread's renderer.
  using Job = std::function<void(Renderer&, Image*)>;
  // Receives the frames in submission order, on the submitting thread.
  using Sink = std::function<void(const Image&)>;

  // Starts `threads` (>= 1) renderers, each made by `make` on its own thread
  // (one at a time: a Renderer sets the model's offscreen size). At most
  // capacity() frames are in flight: when Submit returns for frame n, every
  // frame up to n + 1 - capacity() has been sunk, so the caller may reuse
  // the inputs of frame n + 1 - capacity() (e.g. slot n % capacity()).
  // Throws what `make` throws.
  FrameQueue(int threads, const MakeRenderer& make, Sink sink);
  ~FrameQueue();  // stops the workers; frames not sunk are dropped
  FrameQueue(const FrameQueue&) = delete;
  FrameQueue& operator=(const FrameQueue&) = delete;

  int threads() const { return threads_; }
  int capacity() const { return capacity_; }
  // Queues a frame; rethrows the first exception of a job or of the sink.
  void Submit(Job job);
  // Waits for all frames and sinks them; rethrows as Submit.
  void Finish();

 private:
  void Work(const MakeRenderer& make);
  void SinkReady(bool wait_for_one);
  void Stop();

  const int threads_;
  const int capacity_;
  Sink sink_;
  std::unique_ptr<Renderer> inline_;  // threads == 1
  std::mutex mutex_;
  std::condition_variable work_cv_, done_cv_;
  std::deque<std::pair<std::int64_t, Job>> jobs_;
  std::map<std::int64_t, Image> done_;
  std::int64_t submitted_ = 0, sunk_ = 0;
  int ready_ = 0;  // workers that made their renderer
  bool stop_ = false;
  std::exception_ptr error_;
  std::vector<std::thread> workers_;
};

// The end of a video command's frame queue: each frame, in order, to the
// video's encoder, or without one (a .png output) kept and written at
// Finish; calls `frame_done` after each frame and times the encoding.
class FrameSink {
 public:
  FrameSink(std::unique_ptr<VideoWriter> video, std::string png_path, int frames,
            std::function<void(int done, int total)> frame_done)
      : video_(std::move(video)), png_path_(std::move(png_path)), frames_(frames),
        frame_done_(std::move(frame_done)) {}
  void operator()(const Image& frame) {
    const auto t0 = Clock::now();
    if (video_) {
      video_->AddFrame(frame);
    } else {
      last_ = frame;
    }
    encode_s_ += Seconds(t0, Clock::now());
    if (frame_done_) frame_done_(++sunk_, frames_);
  }
  // Finishes the video, or writes the last frame as the PNG.
  void Finish() {
    const auto t0 = Clock::now();
    if (video_) {
      video_->Finish();
    } else {
      WritePng(png_path_, last_);
    }
    encode_s_ += Seconds(t0, Clock::now());
  }
  // Seconds spent encoding and writing so far.
  double encode_seconds() const { return encode_s_; }

 private:
  std::unique_ptr<VideoWriter> video_;
  std::string png_path_;
  int frames_;
  std::function<void(int done, int total)> frame_done_;
  Image last_;
  int sunk_ = 0;
  double encode_s_ = 0;
};

}  // namespace rtw::media

#endif  // RTW_MEDIA_FRAME_QUEUE_H_
