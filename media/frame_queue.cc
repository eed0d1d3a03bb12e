#include "rtwin/media/frame_queue.h"

#include <algorithm>
#include <stdexcept>

namespace rtw::media {

int RenderThreads(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

FrameQueue::FrameQueue(int threads, const MakeRenderer& make, Sink sink)
    : threads_(std::max(1, threads)), capacity_(threads_ == 1 ? 1 : 2 * threads_),
      sink_(std::move(sink)) {
  if (threads_ == 1) {
    inline_ = make();
    return;
  }
  // Renderers are made one after another (each sets the model's offscreen
  // size and loads GL), each on the thread that renders with it: an OSMesa
  // context is current on one thread only.
  for (int i = 0; i < threads_; ++i) {
    workers_.emplace_back([this, &make] { Work(make); });
    std::unique_lock lock(mutex_);
    done_cv_.wait(lock, [&] { return ready_ == i + 1 || error_; });
    if (error_) {
      lock.unlock();
      Stop();
      std::rethrow_exception(error_);
    }
  }
}

FrameQueue::~FrameQueue() { Stop(); }

void FrameQueue::Stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  work_cv_.notify_all();
  for (std::thread& t : workers_) {
    if (t.joinable()) t.join();
  }
  workers_.clear();
}

void FrameQueue::Work(const MakeRenderer& make) {
  std::unique_ptr<Renderer> renderer;
  try {
    renderer = make();
  } catch (...) {
    std::lock_guard lock(mutex_);
    error_ = std::current_exception();
    done_cv_.notify_all();
    return;
  }
  {
    std::lock_guard lock(mutex_);
    ++ready_;
  }
  done_cv_.notify_all();
  for (;;) {
    std::pair<std::int64_t, Job> job;
    {
      std::unique_lock lock(mutex_);
      work_cv_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
      if (stop_) break;
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    Image image;
    std::exception_ptr error;
    try {
      job.second(*renderer, &image);
    } catch (...) {
      error = std::current_exception();
    }
    {
      std::lock_guard lock(mutex_);
      if (error && !error_) error_ = error;
      done_[job.first] = std::move(image);
    }
    done_cv_.notify_all();
  }
  renderer.reset();  // its context is destroyed on its own thread
}

void FrameQueue::SinkReady(bool wait_for_one) {
  for (;;) {
    Image image;
    {
      std::unique_lock lock(mutex_);
      if (wait_for_one) {
        done_cv_.wait(lock, [&] { return error_ || done_.count(sunk_) > 0; });
      }
      if (error_) std::rethrow_exception(error_);
      const auto it = done_.find(sunk_);
      if (it == done_.end()) return;
      image = std::move(it->second);
      done_.erase(it);
    }
    sink_(image);
    ++sunk_;
    wait_for_one = false;
  }
}

void FrameQueue::Submit(Job job) {
  if (inline_) {
    Image image;
    job(*inline_, &image);
    sink_(image);
    ++submitted_;
    ++sunk_;
    return;
  }
  {
    std::lock_guard lock(mutex_);
    if (error_) std::rethrow_exception(error_);
    jobs_.emplace_back(submitted_++, std::move(job));
  }
  work_cv_.notify_one();
  SinkReady(false);
  while (submitted_ - sunk_ >= capacity_) SinkReady(true);
}

void FrameQueue::Finish() {
  if (inline_) return;
  while (sunk_ < submitted_) SinkReady(true);
}

}  // namespace rtw::media
