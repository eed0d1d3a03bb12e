// Tracked trials: 6-DOF instrument poses over time, and the readers of the
// three input formats replay understands (docs/replay.md):
//   rtwin    rtwin's own CSV (t,arm,x,y,z,qw,qx,qy,qz), written by synth-trial;
//   jigsaws  JIGSAWS kinematics (76 whitespace-separated columns at 30 Hz);
//   dlfd     d-lfd dVRK trials (Arm1_/Arm2_Test_<N>_CPose.csv, no time).
//
// Every reader validates the whole file before returning and throws
// rtw::InputError ("file:line:column: column 'x': ...") on the first problem,
// so a caller that reads all inputs before writing anything never leaves
// half-written output.
#ifndef RTW_REPLAY_TRIAL_H_
#define RTW_REPLAY_TRIAL_H_

#include <ostream>
#include <string>
#include <vector>

#include "rtwin/src/se3.h"

namespace rtw::replay {

// One tracked instrument: poses X_X,tool(t) of the tracked frame in the
// tracker frame X at strictly increasing times.
struct Stream {
  std::string name;              // "left", "right", "arm1", ... (placement key)
  std::vector<double> t;         // s, strictly increasing (n)
  std::vector<Pose<double>> X;   // X_X,tool (n), rotations orthonormal
};

// What a reader had to repair; reported in report.json.
struct ReaderNotes {
  // JIGSAWS: largest and mean Frobenius norm of R^T R - I before
  // re-orthonormalisation, and the largest Frobenius norm of the repair
  // R - R_repaired (unitless; R_repaired the nearest rotation).
  double max_orthonormality_error = 0;
  double mean_orthonormality_error = 0;
  double max_rotation_correction = 0;
  int repaired_rotations = 0;  // rotations whose error exceeded 1e-9
};

struct Trial {
  std::string name;    // short name (file stem), used in reports
  std::string path;    // the file read (the first of a d-lfd pair)
  std::string format;  // "rtwin", "jigsaws", "dlfd", "synthetic"
  std::vector<Stream> streams;
  ReaderNotes notes;
  std::vector<std::string> comments;  // free text from '#' lines (rtwin)

  // The stream with this name, or nullptr.
  const Stream* Find(const std::string& stream) const;
};

enum class TrialFormat { kAuto, kRtwin, kJigsaws, kDlfd };

// "auto", "rtwin", "jigsaws", "dlfd"; throws std::invalid_argument otherwise.
TrialFormat TrialFormatFromWord(const std::string& word);
const char* TrialFormatWord(TrialFormat format);

// Guesses the format from the file name: Arm{1,2}_*.csv is dlfd, *.txt is
// jigsaws, anything else rtwin.
TrialFormat DetectTrialFormat(const std::string& path);

// Tolerances of the readers.
inline constexpr double kQuaternionNormTolerance = 1e-6;  // | |q| - 1 |
// JIGSAWS rotations are stored with few digits; larger errors than this mean
// a wrong column or a corrupt file rather than rounding.
inline constexpr double kJigsawsOrthonormalityTolerance = 0.1;  // |R^T R - I|_F

// rtwin trial CSV. `# units: mm` (or `# units: m`) before the header sets the
// position unit; other '#' lines are comments. Columns by name (any order,
// extra columns ignored).
Trial ReadRtwinTrial(const std::string& path);

// JIGSAWS kinematics: no header, 76 columns, one row per sample at `rate`
// (Hz). Columns 39-57 (1-based) become stream "left" (PSM1), 58-76 "right"
// (PSM2): position (m), rotation (row-major), 6 velocities, gripper angle.
// Rotations are re-orthonormalised (nearest rotation, SVD) and the repair is
// reported in Trial::notes.
Trial ReadJigsawsTrial(const std::string& path, double rate = 30.0);

// d-lfd trial: `path` is either file of a pair Arm1_Test_<N>_CPose.csv /
// Arm2_Test_<N>_CPose.csv; the partner beside it is read too when present.
// Rows qx,qy,qz,qw,x,y,z (m) at `rate` (Hz). Streams "arm1" and "arm2".
Trial ReadDlfdTrial(const std::string& path, double rate = 20.0);

// Dispatches on the format (kAuto: DetectTrialFormat). `rate` applies to
// the formats without time stamps (<= 0: the format's default).
Trial ReadTrial(const std::string& path, TrialFormat format, double rate = 0);

// The paths naming distinct trials, in order: of the two files of a d-lfd
// pair only the first given is kept.
std::vector<std::string> UniqueTrialPaths(const std::vector<std::string>& paths,
                                          TrialFormat format);

// Reads many trials; d-lfd files of the same pair are read once.
std::vector<Trial> ReadTrials(const std::vector<std::string>& paths,
                              TrialFormat format, double rate = 0);

// Writes a trial in the rtwin format (metres, rows in time order; streams
// must be named "left" or "right"). `comments` become '#' lines on top.
void WriteRtwinTrial(const Trial& trial, std::ostream& out);

}  // namespace rtw::replay

#endif  // RTW_REPLAY_TRIAL_H_
