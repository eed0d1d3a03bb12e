// rtwin ik / rtwin fk: the closed-form IK and the Newton FK over CSV files
// (formats in docs/formats.md).
#include <cmath>
#include <memory>
#include <optional>
#include <vector>

#include <fmt/format.h>

#include "cli/common.h"
#include "cli/core_commands.h"
#include "rtwin/src/base/csv.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/src/kinematics_batch.h"

namespace rtw::cli {
namespace {

std::string Num(double x) { return std::isfinite(x) ? fmt::format("{:.17g}", x) : "nan"; }


std::vector<Pose<double>> ReadPoses(const std::string& path, bool normalize) {
  const CsvTable table = ReadCsv(path);
  const char* names[] = {"x", "y", "z", "qw", "qx", "qy", "qz"};
  int col[7];
  for (int k = 0; k < 7; ++k) col[k] = table.RequireColumn(names[k]);
  std::vector<Pose<double>> poses;
  poses.reserve(table.rows.size());
  for (const CsvRow& row : table.rows) {
    double v[7];
    for (int k = 0; k < 7; ++k) v[k] = table.Number(row, col[k]);
    Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    const double norm = q.norm();
    if (std::abs(norm - 1.0) > kPoseQuaternionTolerance) {
      if (!normalize || norm < kMinPoseQuaternionNorm) {
        table.Fail(row, col[3],
                   fmt::format("quaternion (qw,qx,qy,qz) has norm {:.9g}, off unit "
                               "by {:.3g} > {:g}{}",
                               norm, std::abs(norm - 1.0), kPoseQuaternionTolerance,
                               norm < kMinPoseQuaternionNorm ? "" : " (pass --normalize to normalise it)"));
      }
    }
    q.normalize();
    poses.push_back(PoseFromQuaternion(Eigen::Vector3d(v[0], v[1], v[2]), q));
  }
  return poses;
}

}  // namespace

void AddIkCommand(CLI::App* app) {
  struct Args {
    std::string geometry, in, out;
    bool exact = false, normalize = false, no_limits = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand(
      "ik", "Closed-form inverse kinematics: poses of E in F -> all joints");
  AddGeometryOption(cmd, &args->geometry);
  cmd->add_option("--in", args->in, "Input CSV: x,y,z,qw,qx,qy,qz (X_FE; m, unit quaternion)")
      ->required();
  cmd->add_option("--out", args->out,
                  "Output CSV: status,l1,l2,l3,t1,...,t6,m4,m5,m6 (m, rad)")
      ->required();
  cmd->add_flag("--exact", args->exact,
                "Exact leg lengths with the lead-screw pitch (default: the "
                "thesis approximation, pitch neglected)");
  cmd->add_flag("--normalize", args->normalize,
                "Normalise quaternions whose norm is off unit by more than 1e-6");
  cmd->add_flag("--no-limits", args->no_limits,
                "Do not report joint-limit and stroke violations");
  cmd->callback([args] {
    const SlaveGeometry g = ActiveGeometry(args->geometry);
    const std::vector<Pose<double>> poses = ReadPoses(args->in, args->normalize);
    IkOptions options;
    options.legs = args->exact ? LegModel::kExact : LegModel::kApproximate;
    options.check_limits = !args->no_limits;
    AtomicFile file(args->out, nullptr);  // a joints or poses CSV
    std::ostream& out = file.stream();
    out << "status,l1,l2,l3,t1,t2,t3,t4,t5,t6,m4,m5,m6\n";
    for (const Pose<double>& X_FE : poses) {
      const IkSolution<double> s = SolveIk(g, X_FE, options);
      out << StatusWord(s.status);
      const bool ok = JointsComputed(s.status);
      const SlaveJoints<double>& q = s.q;
      for (double x : {q.l[0], q.l[1], q.l[2], q.t[0], q.t[1], q.t[2], q.t[3],
                       q.t[4], q.t[5], q.m4, q.m5, q.m6}) {
        out << ',' << (ok ? Num(x) : "nan");
      }
      out << '\n';
    }
    file.Commit();
  });
}

void AddFkCommand(CLI::App* app) {
  struct Args {
    std::string geometry, in, out;
    bool exact = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand(
      "fk", "Forward kinematics: l1,l2,l3,t6,m5,m6 -> pose of E in F");
  AddGeometryOption(cmd, &args->geometry);
  cmd->add_option("--in", args->in,
                  "Input CSV with columns l1,l2,l3,t6,m5,m6 (m, rad; e.g. the "
                  "output of rtwin ik)")
      ->required();
  cmd->add_option("--out", args->out, "Output CSV: status,x,y,z,qw,qx,qy,qz (m)")
      ->required();
  cmd->add_flag("--exact", args->exact, "Exact leg model (lead-screw pitch)");
  cmd->callback([args] {
    const SlaveGeometry g = ActiveGeometry(args->geometry);
    const CsvTable table = ReadCsv(args->in);
    const char* names[] = {"l1", "l2", "l3", "t6", "m5", "m6"};
    int col[6];
    for (int k = 0; k < 6; ++k) col[k] = table.RequireColumn(names[k]);
    const int status_col = table.FindColumn("status");

    // Parse everything first: no output unless the whole input is valid.
    struct Input {
      std::optional<std::string> passthrough;  // a non-ok status from ik
      double v[6];
    };
    std::vector<Input> inputs;
    for (const CsvRow& row : table.rows) {
      Input in{};
      if (status_col >= 0) {
        const std::string& word = row.fields[status_col];
        const std::optional<Status> s = StatusFromWord(word);
        if (!s) table.Fail(row, status_col, fmt::format("unknown status '{}'", word));
        if (!JointsComputed(*s)) {
          in.passthrough = word;
          inputs.push_back(in);
          continue;
        }
      }
      for (int k = 0; k < 6; ++k) in.v[k] = table.Number(row, col[k]);
      inputs.push_back(in);
    }

    FkOptions options;
    options.legs = args->exact ? LegModel::kExact : LegModel::kApproximate;
    AtomicFile file(args->out, nullptr);  // a joints or poses CSV
    std::ostream& out = file.stream();
    out << "status,x,y,z,qw,qx,qy,qz\n";
    for (const Input& in : inputs) {
      if (in.passthrough) {
        out << *in.passthrough << ",nan,nan,nan,nan,nan,nan,nan\n";
        continue;
      }
      const FkSolution<double> s =
          SolveFk(g, {in.v[0], in.v[1], in.v[2]}, in.v[3], in.v[4], in.v[5], options);
      // Warm start from the last converged sample (trajectories move little).
      if (s.status == Status::kOk) {
        options.warm_start = std::array<double, 3>{s.q.t[0], s.q.t[1], s.q.t[2]};
      }
      out << StatusWord(s.status);
      const bool have_pose = s.status != Status::kInvalidInput &&
                             s.status != Status::kNoConvergence &&
                             s.status != Status::kSingular;
      const Eigen::Quaterniond q = QuaternionFromRotation(s.X_FE.R);
      for (double x : {s.X_FE.p.x(), s.X_FE.p.y(), s.X_FE.p.z(), q.w(), q.x(),
                       q.y(), q.z()}) {
        out << ',' << (have_pose ? Num(x) : "nan");
      }
      out << '\n';
    }
    file.Commit();
  });
}

}  // namespace rtw::cli
