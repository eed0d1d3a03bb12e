#include "rtwin/calibration/recording.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include <fmt/format.h>

#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/text.h"

namespace rtw::calibration {
namespace {

constexpr double kQuaternionTolerance = 1e-3;

// Numbers of a metadata value ("0.33 0.33 0.33").
std::vector<double> MetaNumbers(const std::string& path, int line, const std::string& key,
                                const std::string& value, std::size_t count) {
  std::vector<double> out;
  std::istringstream in(value);
  std::string item;
  while (in >> item) {
    double x = 0;
    if (!ParseDecimal(item, &x)) {
      throw InputError(path, line, 0,
                       fmt::format("metadata '{}': expected a number, got '{}'", key, Clip(item)));
    }
    out.push_back(x);
  }
  if (out.size() != count) {
    throw InputError(path, line, 0,
                     fmt::format("metadata '{}': expected {} number(s), got {}", key, count,
                                 out.size()));
  }
  return out;
}

// Indices of a group of columns: all present, none present (empty result), or
// an error naming the first missing one.
std::vector<int> ColumnGroup(const CsvTable& table, const std::vector<std::string>& names,
                             const std::string& what) {
  std::vector<int> idx;
  int present = 0;
  for (const std::string& n : names) {
    idx.push_back(table.FindColumn(n));
    if (idx.back() >= 0) ++present;
  }
  if (present == 0) return {};
  if (present != static_cast<int>(names.size())) {
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (idx[k] < 0) table.RequireColumn(names[k]);  // throws, naming it
    }
  }
  (void)what;
  return idx;
}

bool AllEmpty(const CsvRow& row, const std::vector<int>& cols) {
  for (int c : cols) {
    if (!row.fields[c].empty()) return false;
  }
  return true;
}

std::string Num(double x) { return fmt::format("{:.12g}", x); }

}  // namespace

Recording ReadRecording(const std::string& path) {
  const CsvTable table = ReadCsv(path);
  Recording rec;
  rec.source = path;

  // Metadata: "# key: value" comment lines.
  bool have_version = false;
  std::optional<double> m_per_count;
  std::optional<std::vector<double>> zero;
  for (const auto& [line, text] : table.comments) {
    const std::size_t colon = text.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = Trim(text.substr(0, colon));
    const std::string value = Trim(text.substr(colon + 1));
    if (key == "rtw_recording") {
      if (value != "1") {
        throw InputError(path, line, 0,
                         fmt::format("unsupported recording format version '{}' (this rtwin "
                                     "reads version 1)",
                                     value));
      }
      have_version = true;
    } else if (key == "arm") {
      // Checked against the model's arm by the calibrations (jobs.h).
      if (value != "left" && value != "right") {
        throw InputError(path, line, 0,
                         fmt::format("metadata 'arm': '{}' is not left or right", Clip(value)));
      }
      rec.arm = value;
    } else if (key == "robot") {
      if (value.empty()) throw InputError(path, line, 0, "metadata 'robot' is empty");
      rec.robot = value;
    } else if (key == "tracker_sigma_position" || key == "tracker_sigma_orientation") {
      const double s = MetaNumbers(path, line, key, value, 1)[0];
      if (!(s > 0)) {
        throw InputError(path, line, 0, fmt::format("metadata '{}' must be > 0", key));
      }
      (key == "tracker_sigma_position" ? rec.sigma_position : rec.sigma_orientation) = s;
    } else if (key == "leg_m_per_count") {
      m_per_count = MetaNumbers(path, line, key, value, 1)[0];
      if (!(*m_per_count > 0)) {
        throw InputError(path, line, 0, "metadata 'leg_m_per_count' must be > 0");
      }
    } else if (key == "leg_zero_m") {
      zero = MetaNumbers(path, line, key, value, 3);
    }
  }
  if (!have_version) {
    throw InputError(path, table.header_line, 0,
                     "not an rtw recording: the metadata line '# rtw_recording: 1' is missing "
                     "before the header");
  }

  const int c_t = table.RequireColumn("t");
  std::vector<int> c_leg = ColumnGroup(table, {"l1", "l2", "l3"}, "leg lengths");
  const std::vector<int> c_counts =
      ColumnGroup(table, {"leg1_counts", "leg2_counts", "leg3_counts"}, "leg counts");
  if (!c_leg.empty() && !c_counts.empty()) {
    throw InputError(path, table.header_line, 0,
                     "give the legs either as lengths (l1,l2,l3) or as encoder counts "
                     "(leg1_counts..leg3_counts), not both");
  }
  if (c_leg.empty() && c_counts.empty()) table.RequireColumn("l1");  // throws
  if (!c_counts.empty()) {
    rec.leg_units = LegUnits::kCounts;
    if (!m_per_count || !zero) {
      throw InputError(path, table.header_line, 0,
                       "leg encoder counts need the metadata lines '# leg_m_per_count: <m>' "
                       "and '# leg_zero_m: <l1> <l2> <l3>'");
    }
    rec.leg_m_per_count = *m_per_count;
    for (int i = 0; i < 3; ++i) rec.leg_zero_m[i] = (*zero)[i];
    c_leg = c_counts;
  }
  const int c_t6 = table.RequireColumn("t6");
  const int c_m[3] = {table.RequireColumn("motor1"), table.RequireColumn("motor2"),
                      table.RequireColumn("motor3")};
  const std::vector<int> c_pos =
      ColumnGroup(table, {"tracker_x", "tracker_y", "tracker_z"}, "tracker position");
  const std::vector<int> c_quat = ColumnGroup(
      table, {"tracker_qw", "tracker_qx", "tracker_qy", "tracker_qz"}, "tracker rotation");
  if (!c_quat.empty() && c_pos.empty()) table.RequireColumn("tracker_x");  // throws
  rec.has_orientation = !c_quat.empty();
  const std::vector<int> c_force = ColumnGroup(table, {"force_x", "force_y", "force_z"}, "force");
  const std::vector<int> c_cmd =
      ColumnGroup(table,
                  {"cmd_leg1", "cmd_leg2", "cmd_leg3", "cmd_t6", "cmd_motor1", "cmd_motor2",
                   "cmd_motor3"},
                  "commands");
  const std::vector<int> c_wrist = ColumnGroup(table, {"m5", "m6"}, "wrist");

  std::vector<int> c_pose = c_pos;
  c_pose.insert(c_pose.end(), c_quat.begin(), c_quat.end());
  for (const CsvRow& row : table.rows) {
    RecordingSample s;
    s.line = row.line;
    s.t = table.Number(row, c_t);
    if (!rec.samples.empty() && !(s.t > rec.samples.back().t)) {
      table.Fail(row, c_t,
                 fmt::format("time {} does not increase (previous row: {})", s.t,
                             rec.samples.back().t));
    }
    for (int i = 0; i < 3; ++i) {
      const double v = table.Number(row, c_leg[i]);
      if (rec.leg_units == LegUnits::kCounts) {
        if (std::abs(v - std::round(v)) > 1e-9) {
          table.Fail(row, c_leg[i], fmt::format("encoder counts must be integers, got {}", v));
        }
        s.leg[i] = rec.leg_zero_m[i] + v * rec.leg_m_per_count;
      } else {
        s.leg[i] = v;
      }
    }
    s.gross_rotation = table.Number(row, c_t6);
    for (int k = 0; k < 3; ++k) s.motor[k] = table.Number(row, c_m[k]);
    if (!c_pos.empty() && !AllEmpty(row, c_pose)) {
      for (int c : c_pose) {
        if (row.fields[c].empty()) {
          table.Fail(row, c,
                     "empty field in a partly filled tracker pose (leave all tracker fields "
                     "empty for a lost marker)");
        }
      }
      Pose<double> X;
      X.p = Eigen::Vector3d(table.Number(row, c_pos[0]), table.Number(row, c_pos[1]),
                            table.Number(row, c_pos[2]));
      if (!c_quat.empty()) {
        Eigen::Quaterniond q(table.Number(row, c_quat[0]), table.Number(row, c_quat[1]),
                             table.Number(row, c_quat[2]), table.Number(row, c_quat[3]));
        const double norm = q.norm();
        if (std::abs(norm - 1.0) > kQuaternionTolerance) {
          table.Fail(row, c_quat[0],
                     fmt::format("quaternion (tracker_qw..qz) has norm {:.6g}, off unit by "
                                 "more than {:g}",
                                 norm, kQuaternionTolerance));
        }
        q.normalize();
        X.R = q.toRotationMatrix();
      }
      s.X_XM = X;
    }
    if (!c_force.empty()) {
      s.force = Eigen::Vector3d(table.Number(row, c_force[0]), table.Number(row, c_force[1]),
                                table.Number(row, c_force[2]));
    }
    if (!c_cmd.empty()) {
      std::array<double, 7> u;
      for (int k = 0; k < 7; ++k) u[k] = table.Number(row, c_cmd[k]);
      s.command = u;
    }
    if (!c_wrist.empty()) {
      s.wrist = std::array<double, 2>{table.Number(row, c_wrist[0]),
                                      table.Number(row, c_wrist[1])};
    }
    rec.samples.push_back(s);
  }
  if (rec.samples.empty()) {
    throw InputError(path, table.header_line, 0, "the recording has no samples");
  }
  return rec;
}

std::string RecordingCsv(const Recording& rec, std::vector<int>* lines) {
  const bool counts = rec.leg_units == LegUnits::kCounts;
  bool pose = false, force = false, cmd = false, wrist = false;
  for (const RecordingSample& s : rec.samples) {
    pose |= s.X_XM.has_value();
    force |= s.force.has_value();
    cmd |= s.command.has_value();
    wrist |= s.wrist.has_value();
  }
  std::ostringstream out;
  out << "# rtw_recording: 1\n";
  out << "# Robot recording for rtwin calibrate (docs/calibration.md). SI units.\n";
  if (!rec.robot.empty()) out << "# robot: " << rec.robot << "\n";
  if (!rec.arm.empty()) out << "# arm: " << rec.arm << "\n";
  if (rec.sigma_position) out << "# tracker_sigma_position: " << Num(*rec.sigma_position) << "\n";
  if (rec.sigma_orientation) {
    out << "# tracker_sigma_orientation: " << Num(*rec.sigma_orientation) << "\n";
  }
  if (counts) {
    out << "# leg_m_per_count: " << Num(rec.leg_m_per_count) << "\n";
    out << "# leg_zero_m: " << Num(rec.leg_zero_m[0]) << " " << Num(rec.leg_zero_m[1]) << " "
        << Num(rec.leg_zero_m[2]) << "\n";
  }
  out << "t," << (counts ? "leg1_counts,leg2_counts,leg3_counts" : "l1,l2,l3")
      << ",t6,motor1,motor2,motor3";
  if (pose) {
    out << ",tracker_x,tracker_y,tracker_z";
    if (rec.has_orientation) out << ",tracker_qw,tracker_qx,tracker_qy,tracker_qz";
  }
  if (force) out << ",force_x,force_y,force_z";
  if (cmd) out << ",cmd_leg1,cmd_leg2,cmd_leg3,cmd_t6,cmd_motor1,cmd_motor2,cmd_motor3";
  if (wrist) out << ",m5,m6";
  out << "\n";
  if (lines != nullptr) {
    // One line per sample after the metadata and the header.
    const std::string head = out.str();
    const int header_lines = static_cast<int>(std::count(head.begin(), head.end(), '\n'));
    lines->clear();
    for (std::size_t k = 0; k < rec.samples.size(); ++k) {
      lines->push_back(header_lines + static_cast<int>(k) + 1);
    }
  }
  for (const RecordingSample& s : rec.samples) {
    out << Num(s.t);
    for (int i = 0; i < 3; ++i) {
      if (counts) {
        out << ',' << fmt::format("{:.0f}", std::round((s.leg[i] - rec.leg_zero_m[i]) /
                                                       rec.leg_m_per_count));
      } else {
        out << ',' << Num(s.leg[i]);
      }
    }
    out << ',' << Num(s.gross_rotation);
    for (int k = 0; k < 3; ++k) out << ',' << Num(s.motor[k]);
    if (pose) {
      if (s.X_XM) {
        for (int k = 0; k < 3; ++k) out << ',' << Num(s.X_XM->p[k]);
        if (rec.has_orientation) {
          const Eigen::Quaterniond q = QuaternionFromRotation(s.X_XM->R);
          out << ',' << Num(q.w()) << ',' << Num(q.x()) << ',' << Num(q.y()) << ','
              << Num(q.z());
        }
      } else {
        out << (rec.has_orientation ? ",,,,,,," : ",,,");
      }
    }
    if (force) {
      for (int k = 0; k < 3; ++k) out << ',' << (s.force ? Num((*s.force)[k]) : "0");
    }
    if (cmd) {
      for (int k = 0; k < 7; ++k) out << ',' << (s.command ? Num((*s.command)[k]) : "0");
    }
    if (wrist) {
      for (int k = 0; k < 2; ++k) out << ',' << (s.wrist ? Num((*s.wrist)[k]) : "0");
    }
    out << '\n';
  }
  return out.str();
}

void WriteRecording(const Recording& rec, const std::string& path) {
  AtomicFile file(path, nullptr);  // a CSV
  file.stream() << RecordingCsv(rec);
  file.Commit();
}

}  // namespace rtw::calibration
