// H.264 MP4 videos and PNG stills through the ffmpeg program, spawned with an
// argument vector (no shell) and fed raw RGB frames through a pipe. Output goes
// to a temporary file renamed over the target only when complete.
#ifndef RTW_MEDIA_VIDEO_H_
#define RTW_MEDIA_VIDEO_H_

#include <memory>
#include <string>
#include <sys/types.h>

#include "rtwin/media/renderer.h"
#include "rtwin/src/base/output.h"

namespace rtw::media {

struct VideoOptions {
  double fps = 30;
  int crf = 20;                  // x264 quality (0 lossless .. 51 worst)
  std::string preset = "veryfast";
};

class VideoWriter {
 public:
  // Starts ffmpeg writing `path` (.mp4) for frames of width x height (even
  // sizes; x264 with yuv420p needs them). Throws std::runtime_error when
  // ffmpeg cannot be started or the directory is not writable.
  VideoWriter(std::string path, int width, int height, const VideoOptions& options = {});
  ~VideoWriter();  // an unfinished video is discarded
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  void AddFrame(const Image& frame);
  // Closes the pipe, waits for ffmpeg and renames the file into place.
  void Finish();
  int frames() const { return frames_; }

 private:
  void Abort();
  std::string path_, tmp_path_;
  std::unique_ptr<TemporaryPath> tmp_;  // removed on a signal
  int width_, height_;
  pid_t pid_ = -1;
  int fd_ = -1;
  int frames_ = 0;
  bool finished_ = false;
};

// Writes one image as PNG (atomically).
void WritePng(const std::string& path, const Image& image);

// Throws InputError naming `path` when a video or image cannot be written
// there (its folder missing, a file where a folder should be, no
// permission): called before rendering, so that a bad --out fails at once.
void CheckVideoTarget(const std::string& path);

// True when `path` ends with `suffix` (case-insensitive).
bool HasExtension(const std::string& path, const std::string& suffix);

}  // namespace rtw::media

#endif  // RTW_MEDIA_VIDEO_H_
