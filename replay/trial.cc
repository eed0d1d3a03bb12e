#include "rtwin/replay/trial.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <stdexcept>

#include <Eigen/SVD>
#include <fmt/format.h>

#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/text.h"

namespace rtw::replay {
namespace {

namespace fs = std::filesystem;

// Quaternion (w, x, y, z) checked against unit norm; `column` is where the
// error points (the first quaternion column).
Eigen::Matrix3d CheckedQuaternion(const CsvTable& table, const CsvRow& row,
                                  int column, double w, double x, double y,
                                  double z, const char* order) {
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (!(std::abs(norm - 1.0) <= kQuaternionNormTolerance)) {
    table.Fail(row, column,
               fmt::format("quaternion ({}) has norm {:.9g}, off unit by {:.3g} > {:g}",
                           order, norm, std::abs(norm - 1.0), kQuaternionNormTolerance));
  }
  q.normalize();  // the remaining <= 1e-6 so that R is orthonormal to 1e-15
  return q.toRotationMatrix();
}

// Strictly increasing time per stream; `last` holds (time, line) per stream.
void CheckTime(const CsvTable& table, const CsvRow& row, int column, double t,
               const std::string& stream,
               std::map<std::string, std::pair<double, int>>* last) {
  const auto it = last->find(stream);
  if (it != last->end() && !(t > it->second.first)) {
    table.Fail(row, column,
               fmt::format("time {:g} s is not after the previous sample of arm "
                           "'{}' ({:g} s at line {})",
                           t, stream, it->second.first, it->second.second));
  }
  (*last)[stream] = {t, row.line};
}

Stream* StreamNamed(Trial* trial, const std::string& name) {
  for (Stream& s : trial->streams) {
    if (s.name == name) return &s;
  }
  trial->streams.push_back(Stream{name, {}, {}});
  return &trial->streams.back();
}

void RequireRows(const CsvTable& table) {
  if (table.rows.empty()) throw InputError(table.path, 0, 0, "no samples in the file");
}

void CheckRate(double rate, const std::string& format) {
  if (!(rate > 0 && std::isfinite(rate))) {
    throw OptionError("rate", fmt::format("must be a positive number of Hz for the {} reader, got {}", format, rate));
  }
}

// d-lfd: "Arm1_Test_10_CPose.csv" -> arm 1, suffix "Test_10_CPose.csv".
bool SplitDlfdName(const std::string& path, int* arm, std::string* suffix) {
  const std::string name = fs::path(path).filename().string();
  if (name.size() < 6 || name.compare(0, 3, "Arm") != 0 || name[4] != '_' ||
      (name[3] != '1' && name[3] != '2')) {
    return false;
  }
  *arm = name[3] - '0';
  *suffix = name.substr(5);
  return true;
}

Stream ReadDlfdStream(const std::string& path, const std::string& name, double rate) {
  const CsvTable table = ReadCsv(path, ',', /*has_header=*/false);
  RequireRows(table);
  if (table.rows.front().fields.size() != 7) {
    throw InputError(path, table.rows.front().line, 1,
                     fmt::format("expected 7 comma-separated values qx,qy,qz,qw,x,y,z "
                                 "(d-lfd CPose), found {}",
                                 table.rows.front().fields.size()));
  }
  Stream s;
  s.name = name;
  s.t.reserve(table.rows.size());
  s.X.reserve(table.rows.size());
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const CsvRow& row = table.rows[i];
    double v[7];
    for (int k = 0; k < 7; ++k) v[k] = table.Number(row, k);
    const Eigen::Matrix3d R =
        CheckedQuaternion(table, row, 0, v[3], v[0], v[1], v[2], "qx,qy,qz,qw");
    s.t.push_back(static_cast<double>(i) / rate);
    s.X.push_back(Pose<double>::Make(R, Eigen::Vector3d(v[4], v[5], v[6])));
  }
  return s;
}

}  // namespace

const Stream* Trial::Find(const std::string& stream) const {
  for (const Stream& s : streams) {
    if (s.name == stream) return &s;
  }
  return nullptr;
}

TrialFormat TrialFormatFromWord(const std::string& word) {
  if (word == "auto") return TrialFormat::kAuto;
  if (word == "rtwin") return TrialFormat::kRtwin;
  if (word == "jigsaws") return TrialFormat::kJigsaws;
  if (word == "dlfd") return TrialFormat::kDlfd;
  throw std::invalid_argument(fmt::format(
      "unknown trial format '{}' (expected auto, rtwin, jigsaws or dlfd)", word));
}

const char* TrialFormatWord(TrialFormat format) {
  switch (format) {
    case TrialFormat::kAuto: return "auto";
    case TrialFormat::kRtwin: return "rtwin";
    case TrialFormat::kJigsaws: return "jigsaws";
    case TrialFormat::kDlfd: return "dlfd";
  }
  return "auto";
}

TrialFormat DetectTrialFormat(const std::string& path) {
  int arm = 0;
  std::string suffix;
  if (SplitDlfdName(path, &arm, &suffix)) return TrialFormat::kDlfd;
  if (fs::path(path).extension() == ".txt") return TrialFormat::kJigsaws;
  return TrialFormat::kRtwin;
}

Trial ReadRtwinTrial(const std::string& path) {
  const CsvTable table = ReadCsv(path);
  Trial trial;
  trial.name = Stem(path);
  trial.path = path;
  trial.format = "rtwin";

  // Units: a `# units: ...` comment before the header.
  double scale = 1.0;
  int units_line = 0;
  for (const auto& [line, text] : table.comments) {
    const std::string body = Trim(text);
    if (body.rfind("units", 0) == 0 && body.find(':') != std::string::npos) {
      const std::string unit = Trim(body.substr(body.find(':') + 1));
      if (line > table.header_line) {
        throw InputError(path, line, 1, "'# units:' must come before the header");
      }
      if (units_line > 0) {
        throw InputError(path, line, 1,
                         fmt::format("a second '# units:' line (the first is line {}); give "
                                     "the units once",
                                     units_line));
      }
      units_line = line;
      if (unit == "mm") {
        scale = 1e-3;
      } else if (unit == "m") {
        scale = 1.0;
      } else {
        throw InputError(path, line, 1,
                         fmt::format("unknown units '{}' (expected m or mm)", Clip(unit)));
      }
    } else {
      trial.comments.push_back(body);
    }
  }

  const char* names[] = {"t", "x", "y", "z", "qw", "qx", "qy", "qz"};
  int col[8];
  for (int k = 0; k < 8; ++k) col[k] = table.RequireColumn(names[k]);
  const int arm_col = table.RequireColumn("arm");
  RequireRows(table);

  std::map<std::string, std::pair<double, int>> last;
  for (const CsvRow& row : table.rows) {
    const std::string& arm = row.fields[arm_col];
    if (arm != "left" && arm != "right") {
      table.Fail(row, arm_col, fmt::format("expected left or right, got '{}'", Clip(arm)));
    }
    double v[8];
    for (int k = 0; k < 8; ++k) v[k] = table.Number(row, col[k]);
    CheckTime(table, row, col[0], v[0], arm, &last);
    const Eigen::Matrix3d R =
        CheckedQuaternion(table, row, col[4], v[4], v[5], v[6], v[7], "qw,qx,qy,qz");
    Stream* s = StreamNamed(&trial, arm);
    s->t.push_back(v[0]);
    s->X.push_back(Pose<double>::Make(R, scale * Eigen::Vector3d(v[1], v[2], v[3])));
  }
  return trial;
}

Trial ReadJigsawsTrial(const std::string& path, double rate) {
  CheckRate(rate, "jigsaws");
  constexpr int kColumns = 76;
  const CsvTable table = ReadCsv(path, ' ', /*has_header=*/false);
  RequireRows(table);
  if (static_cast<int>(table.rows.front().fields.size()) != kColumns) {
    throw InputError(path, table.rows.front().line, 1,
                     fmt::format("expected {} whitespace-separated columns (JIGSAWS "
                                 "kinematics), found {}",
                                 kColumns, table.rows.front().fields.size()));
  }
  Trial trial;
  trial.name = Stem(path);
  trial.path = path;
  trial.format = "jigsaws";
  trial.streams = {Stream{"left", {}, {}}, Stream{"right", {}, {}}};
  double sum_error = 0;
  int rotations = 0;
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const CsvRow& row = table.rows[i];
    // The master columns (0-37) are not replayed but must be numbers too.
    for (int k = 0; k < 38; ++k) table.Number(row, k);
    for (int tool = 0; tool < 2; ++tool) {
      const int base = 38 + 19 * tool;  // 0-based first column of the tool
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) p[k] = table.Number(row, base + k);
      Eigen::Matrix3d R;
      for (int k = 0; k < 9; ++k) R(k / 3, k % 3) = table.Number(row, base + 3 + k);
      for (int k = 12; k < 19; ++k) table.Number(row, base + k);  // validate
      const std::string cols = fmt::format("columns {}-{}", base + 4, base + 12);
      const double det = R.determinant();
      if (!(det > 0)) {
        table.Fail(row, base + 3,
                   fmt::format("rotation ({}) has determinant {:.3g}: not a rotation",
                               cols, det));
      }
      const double error = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
      if (error > kJigsawsOrthonormalityTolerance) {
        table.Fail(row, base + 3,
                   fmt::format("rotation ({}) is not orthonormal: |R^T R - I| = {:.3g} "
                               "> {:g}",
                               cols, error, kJigsawsOrthonormalityTolerance));
      }
      // Nearest rotation in the Frobenius norm: U V^T of the SVD.
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU |
                                                         Eigen::ComputeFullV);
      const Eigen::Matrix3d R_fixed = svd.matrixU() * svd.matrixV().transpose();
      ReaderNotes& n = trial.notes;
      n.max_orthonormality_error = std::max(n.max_orthonormality_error, error);
      n.max_rotation_correction = std::max(n.max_rotation_correction, (R - R_fixed).norm());
      n.repaired_rotations += error > 1e-9;
      sum_error += error;
      ++rotations;
      trial.streams[tool].t.push_back(static_cast<double>(i) / rate);
      trial.streams[tool].X.push_back(Pose<double>::Make(R_fixed, p));
    }
  }
  trial.notes.mean_orthonormality_error = sum_error / rotations;
  return trial;
}

Trial ReadDlfdTrial(const std::string& path, double rate) {
  CheckRate(rate, "dlfd");
  int arm = 0;
  std::string suffix;
  if (!SplitDlfdName(path, &arm, &suffix)) {
    throw InputError(path, 0, 0,
                     "not a d-lfd file name (expected Arm1_<trial>.csv or Arm2_<trial>.csv)");
  }
  Trial trial;
  trial.path = path;
  trial.format = "dlfd";
  std::string name = fs::path(suffix).stem().string();
  if (name.size() > 6 && name.compare(name.size() - 6, 6, "_CPose") == 0) {
    name.resize(name.size() - 6);
  }
  trial.name = name;
  const fs::path dir = fs::path(path).parent_path();
  for (int a = 1; a <= 2; ++a) {
    const std::string file = (dir / fmt::format("Arm{}_{}", a, suffix)).string();
    if (a != arm && !fs::exists(file)) continue;  // a lone file is one stream
    trial.streams.push_back(ReadDlfdStream(a == arm ? path : file, fmt::format("arm{}", a), rate));
  }
  return trial;
}

Trial ReadTrial(const std::string& path, TrialFormat format, double rate) {
  // Checked for every format (the rtwin CSV has its own time stamps and
  // ignores it), so a NaN or negative rate never passes unnoticed.
  if (!(rate == 0 || (rate > 0 && std::isfinite(rate)))) {
    throw OptionError("rate", fmt::format("must be 0 (the format's) or a positive number of Hz, got {}", rate));
  }
  if (format == TrialFormat::kAuto) format = DetectTrialFormat(path);
  switch (format) {
    case TrialFormat::kJigsaws:
      return ReadJigsawsTrial(path, rate == 0 ? 30.0 : rate);
    case TrialFormat::kDlfd:
      return ReadDlfdTrial(path, rate == 0 ? 20.0 : rate);
    case TrialFormat::kAuto:
    case TrialFormat::kRtwin:
      break;
  }
  return ReadRtwinTrial(path);
}

std::vector<std::string> UniqueTrialPaths(const std::vector<std::string>& paths,
                                          TrialFormat format) {
  std::vector<std::string> out;
  std::vector<std::string> seen_pairs;
  for (const std::string& path : paths) {
    const TrialFormat f = format == TrialFormat::kAuto ? DetectTrialFormat(path) : format;
    int arm = 0;
    std::string suffix;
    if (f == TrialFormat::kDlfd && SplitDlfdName(path, &arm, &suffix)) {
      const std::string key =
          (fs::path(path).parent_path() / suffix).lexically_normal().string();
      if (std::find(seen_pairs.begin(), seen_pairs.end(), key) != seen_pairs.end()) continue;
      seen_pairs.push_back(key);
    }
    out.push_back(path);
  }
  return out;
}

std::vector<Trial> ReadTrials(const std::vector<std::string>& paths, TrialFormat format,
                              double rate) {
  std::vector<Trial> trials;
  for (const std::string& path : UniqueTrialPaths(paths, format)) {
    trials.push_back(ReadTrial(path, format, rate));
  }
  return trials;
}

void WriteRtwinTrial(const Trial& trial, std::ostream& out) {
  for (const std::string& c : trial.comments) out << "# " << c << '\n';
  out << "# units: m\n";
  out << "t,arm,x,y,z,qw,qx,qy,qz\n";
  // Merge the streams in time order (ties: stream order).
  std::vector<std::size_t> next(trial.streams.size(), 0);
  for (const Stream& s : trial.streams) {
    if (s.name != "left" && s.name != "right") {
      throw std::invalid_argument(fmt::format(
          "rtwin trial format: stream '{}' must be named left or right", s.name));
    }
  }
  while (true) {
    int best = -1;
    for (std::size_t k = 0; k < trial.streams.size(); ++k) {
      const Stream& s = trial.streams[k];
      if (next[k] >= s.t.size()) continue;
      if (best < 0 || s.t[next[k]] < trial.streams[best].t[next[best]]) {
        best = static_cast<int>(k);
      }
    }
    if (best < 0) break;
    const Stream& s = trial.streams[best];
    const std::size_t i = next[best]++;
    const Eigen::Quaterniond q = QuaternionFromRotation(s.X[i].R);
    const Eigen::Vector3d& p = s.X[i].p;
    out << fmt::format("{:.6f},{},{:.9g},{:.9g},{:.9g},{:.12g},{:.12g},{:.12g},{:.12g}\n",
                       s.t[i], s.name, p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
  }
}

}  // namespace rtw::replay
