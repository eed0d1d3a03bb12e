// rtwin.Geometry, rtwin.ik, rtwin.fk, rtwin.branches: the closed-form IK and
// the Newton FK of one arm (src/kinematics.h) over numpy arrays. Poses are
// X_FE, the wrist centre E in the port frame F: x, y, z (m) and a unit
// quaternion qw, qx, qy, qz. Joints are in the column order of the joints CSV
// of `rtwin ik`: l1, l2, l3 (m), t1..t6 (rad), m4 (m), m5, m6 (rad).
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "python/src/bindings.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/parallel.h"
#include "rtwin/src/geometry_io.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/src/kinematics_batch.h"

namespace rtw::python {
namespace {

constexpr int kMaxJobs = 1024;                 // as `rtwin replay --jobs`
constexpr const char* kPoseColumns[7] = {"x", "y", "z", "qw", "qx", "qy", "qz"};
constexpr const char* kJointColumns[12] = {"l1", "l2", "l3", "t1", "t2", "t3",
                                           "t4", "t5", "t6", "m4", "m5", "m6"};

using PoseArray = nb::ndarray<const double, nb::shape<-1, 7>, nb::c_contig, nb::device::cpu>;
using JointArray = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using StatusArray = nb::ndarray<const std::uint8_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

LegModel Legs(bool exact) { return exact ? LegModel::kExact : LegModel::kApproximate; }

// Checks row k of an (n, 7) pose array as `rtwin ik` checks its CSV: finite,
// the quaternion unit to 1e-6 (any non-zero norm with `normalize`). A
// message names the argument: "poses[k, c]", or, with k < 0, the single
// pose "pose[c]" (branches).
void CheckPoseRow(const double* v, std::ptrdiff_t k, bool normalize) {
  const auto where = [k](int c) {
    if (k < 0) return c < 0 ? std::string("pose") : fmt::format("pose[{}]", c);
    return c < 0 ? fmt::format("poses[{}]", k) : fmt::format("poses[{}, {}]", k, c);
  };
  for (int c = 0; c < 7; ++c) {
    if (!std::isfinite(v[c])) {
      throw std::invalid_argument(
          fmt::format("{} ({}): not a finite number", where(c), kPoseColumns[c]));
    }
  }
  const double norm = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
  if (std::abs(norm - 1.0) > kPoseQuaternionTolerance &&
      (!normalize || norm < kMinPoseQuaternionNorm)) {
    throw std::invalid_argument(fmt::format(
        "{} (qw,qx,qy,qz): quaternion has norm {:.9g}, off unit by {:.3g} > {:g}{}", where(-1),
        norm, std::abs(norm - 1.0), kPoseQuaternionTolerance,
        norm < kMinPoseQuaternionNorm || k < 0 ? "" : " (pass normalize=True to normalise it)"));
  }
}

// The pose of a checked row (the quaternion normalised, as `rtwin ik`).
Pose<double> PoseRow(const double* v, std::ptrdiff_t k, bool normalize) {
  CheckPoseRow(v, k, normalize);
  return PoseFromRow(v);
}

void PutJoints(const SlaveJoints<double>& q, bool computed, double* out) {
  const double nan = std::nan("");
  const double v[12] = {q.l[0], q.l[1], q.l[2], q.t[0], q.t[1], q.t[2],
                        q.t[3], q.t[4], q.t[5], q.m4,   q.m5,   q.m6};
  for (int c = 0; c < 12; ++c) out[c] = computed ? v[c] : nan;
}

using StatusOut = nb::ndarray<std::uint8_t, nb::shape<-1>, nb::c_contig, nb::device::cpu>;
using JointOut = nb::ndarray<double, nb::shape<-1, 12>, nb::c_contig, nb::device::cpu>;

// One pass over the poses, writing straight into the numpy buffers
// (SolveIkRows: the kernel BM_RtwIkBatchAvx2 times, equal to SolveIk). A bad
// row stops its chunk; the first bad row overall is reported after the loop
// (the caller drops the partly written output).
nb::tuple Ik(const PoseArray& poses, const nb::handle& geometry, bool exact, bool check_limits,
             bool normalize, int jobs, const nb::handle& out) {
  // 0 is all cores; more threads than this machine class has are a mistake.
  if (jobs < 0 || jobs > kMaxJobs) {
    throw OptionError("jobs", fmt::format("must be in [0, {}] (0: all cores; got {})", kMaxJobs, jobs));
  }
  const SlaveGeometry g = GeometryArgument(geometry);
  const std::size_t n = poses.shape(0);
  nb::object status_obj, joints_obj;
  std::uint8_t* status = nullptr;
  double* joints = nullptr;
  if (!out.is_none()) {
    // The caller's arrays, used as they are (no conversion: a converted copy
    // would be filled and lost).
    const auto bad_out = [n] {
      return std::invalid_argument(fmt::format(
          "out: expected a pair of writable C-contiguous arrays ((n,) uint8, (n, 12) float64) "
          "for n = {} poses",
          n));
    };
    if (!nb::isinstance<nb::tuple>(out) && !nb::isinstance<nb::list>(out)) throw bad_out();
    if (nb::len(out) != 2) throw bad_out();
    status_obj = out[0];
    joints_obj = out[1];
    StatusOut s;
    JointOut j;
    if (!nb::try_cast(status_obj, s, false) || !nb::try_cast(joints_obj, j, false) ||
        s.shape(0) != n || j.shape(0) != n) {
      throw bad_out();
    }
    status = s.data();
    joints = j.data();
  } else {
    auto s = EmptyArray<std::uint8_t>({n});
    auto j = EmptyArray<double>({n, 12});
    status = s.data();
    joints = j.data();
    status_obj = nb::cast(s);
    joints_obj = nb::cast(j);
  }
  const auto count = static_cast<std::int64_t>(n);
  std::atomic<std::int64_t> first_bad{count};
  {
    nb::gil_scoped_release release;
    const double* in = poses.data();
    IkRowsOptions options;
    options.ik.legs = Legs(exact);
    options.ik.check_limits = check_limits;
    options.normalize = normalize;
    ParallelFor(count, jobs > 0 ? jobs : HardwareJobs(), 4096,
                [&](std::int64_t begin, std::int64_t end) {
                  if (begin > first_bad.load(std::memory_order_relaxed)) return;
                  const auto b = static_cast<std::size_t>(begin);
                  const std::size_t size = static_cast<std::size_t>(end - begin);
                  const std::size_t done =
                      SolveIkRows(g, in + 7 * b, size, options, status + b, joints + 12 * b);
                  if (done < size) {
                    const auto k = static_cast<std::int64_t>(b + done);
                    std::int64_t seen = first_bad.load();
                    while (k < seen && !first_bad.compare_exchange_weak(seen, k)) {
                    }
                  }
                });
  }
  if (const std::int64_t k = first_bad.load(); k < count) {
    CheckPoseRow(poses.data() + 7 * k, static_cast<std::ptrdiff_t>(k), normalize);  // throws
  }
  return nb::make_tuple(status_obj, joints_obj);
}

// The statuses argument of fk: None, or the (n,) uint8 codes of ik. Another
// dtype (float codes, say) is refused, not converted.
std::optional<StatusArray> StatusesArgument(const nb::handle& o) {
  if (o.is_none()) return std::nullopt;
  StatusArray a;
  if (nb::try_cast(o, a, false)) return a;
  bool uint8 = false;
  if (nb::hasattr(o, "dtype")) {
    const nb::object dtype = o.attr("dtype");
    uint8 = nb::cast<std::string>(nb::str(dtype)) == "uint8";
  }
  if (uint8 && nb::try_cast(o, a, true)) return a;  // a strided uint8 array: copied
  throw nb::type_error(fmt::format("statuses: expected None or an (n,) uint8 array (the codes of ik), got {}",
                                   DescribeArgument(o))
                           .c_str());
}

nb::tuple Fk(const JointArray& joints, const nb::handle& geometry, bool exact,
             const nb::handle& statuses_arg) {
  const std::optional<StatusArray> statuses = StatusesArgument(statuses_arg);
  const SlaveGeometry g = GeometryArgument(geometry);
  const std::size_t n = joints.shape(0), width = joints.shape(1);
  if (width != 12 && width != 6) {
    throw std::invalid_argument(fmt::format(
        "joints: expected shape (n, 12) (l1..l3, t1..t6, m4, m5, m6) or (n, 6) (l1, l2, l3, t6, "
        "m5, m6), got (n, {})",
        width));
  }
  if (statuses && statuses->shape(0) != n) {
    throw std::invalid_argument(
        fmt::format("statuses: {} entries for {} joint rows", statuses->shape(0), n));
  }
  // Columns l1, l2, l3, t6, m5, m6 of the input.
  const std::array<int, 6> col = width == 12 ? std::array<int, 6>{0, 1, 2, 8, 10, 11}
                                             : std::array<int, 6>{0, 1, 2, 3, 4, 5};
  // Their names (indices into kJointColumns).
  constexpr std::array<int, 6> col6 = {0, 1, 2, 8, 10, 11};
  std::vector<std::uint8_t> status(n);
  std::vector<double> poses(7 * n, std::nan(""));
  {
    nb::gil_scoped_release release;
    const double* in = joints.data();
    std::vector<bool> pass(n, false);
    for (std::size_t k = 0; k < n; ++k) {
      if (statuses) {
        const int s = statuses->data()[k];
        if (s > static_cast<int>(Status::kSingular)) {
          throw std::invalid_argument(fmt::format("statuses[{}]: unknown status code {}", k, s));
        }
        status[k] = static_cast<std::uint8_t>(s);
        if (!JointsComputed(static_cast<Status>(s))) {
          pass[k] = true;
          continue;
        }
      }
      for (int c = 0; c < 6; ++c) {
        const double x = in[width * k + col[c]];
        if (!std::isfinite(x)) {
          throw std::invalid_argument(fmt::format("joints[{}, {}] ({}): not a finite number", k,
                                                  col[c], kJointColumns[col6[c]]));
        }
      }
    }
    FkOptions options;
    options.legs = Legs(exact);
    for (std::size_t k = 0; k < n; ++k) {
      if (pass[k]) continue;
      const double* v = in + width * k;
      const FkSolution<double> s = SolveFk(g, {v[col[0]], v[col[1]], v[col[2]]}, v[col[3]],
                                           v[col[4]], v[col[5]], options);
      // Warm start from the last converged sample, as `rtwin fk`.
      if (s.status == Status::kOk) {
        options.warm_start = std::array<double, 3>{s.q.t[0], s.q.t[1], s.q.t[2]};
      }
      status[k] = static_cast<std::uint8_t>(s.status);
      const bool have_pose = s.status != Status::kInvalidInput &&
                             s.status != Status::kNoConvergence && s.status != Status::kSingular;
      if (!have_pose) continue;
      const Eigen::Quaterniond q = QuaternionFromRotation(s.X_FE.R);
      const double out[7] = {s.X_FE.p.x(), s.X_FE.p.y(), s.X_FE.p.z(), q.w(), q.x(), q.y(), q.z()};
      for (int c = 0; c < 7; ++c) poses[7 * k + c] = out[c];
    }
  }
  return nb::make_tuple(TakeArray(std::move(status), {n}), TakeArray(std::move(poses), {n, 7}));
}

nb::list Branches(const nb::ndarray<const double, nb::shape<7>, nb::device::cpu>& pose,
                  const nb::handle& geometry, bool exact, bool check_limits) {
  const SlaveGeometry g = GeometryArgument(geometry);
  double v[7];
  for (int c = 0; c < 7; ++c) v[c] = pose(c);
  const Pose<double> X = PoseRow(v, -1, false);
  IkOptions options;
  options.legs = Legs(exact);
  options.check_limits = check_limits;
  const std::vector<IkSolution<double>> all = EnumerateIk(g, X, options);
  nb::list out;
  for (const IkSolution<double>& s : all) {
    std::vector<double> q(12);
    PutJoints(s.q, JointsComputed(s.status), q.data());
    nb::dict d;
    d["status"] = StatusWord(s.status);
    d["joints"] = TakeArray(std::move(q), {12});
    d["branch"] = nb::make_tuple(s.branch.millirobot, s.branch.t3, s.branch.t12, s.branch.t45);
    d["yaw_singular"] = s.yaw_singular;
    out.append(d);
  }
  return out;
}

}  // namespace

SlaveGeometry GeometryArgument(const nb::handle& object) {
  if (object.is_none()) return ReferenceGeometry();
  if (nb::isinstance<SlaveGeometry>(object)) return nb::cast<SlaveGeometry>(object);
  if (nb::isinstance<nb::str>(object) || nb::hasattr(object, "__fspath__")) {
    return LoadGeometry(PathArgument(object, "geometry"));
  }
  throw std::invalid_argument("geometry: expected None, a rtwin.Geometry or a path to a JSON file");
}

void BindKinematics(nb::module_& m) {
  nb::class_<SlaveGeometry>(
      m, "Geometry",
      "Geometry of one slave arm (docs/kinematics.md): lengths in m, the port frame X_BF in "
      "the base B, leg anchors, strokes and joint limits (rad). Same JSON as `rtwin geometry "
      "--json` (docs/formats.md).")
      .def_static("reference", &ReferenceGeometry,
                  "The reference geometry of docs/kinematics.md with the as-built limits.")
      .def_static(
          "from_json",
          [](const nb::handle& json, const std::string& source) {
            return GeometryFromJson(PythonToJson(json, "json"), source);
          },
          nb::arg("json"), nb::arg("source") = "(python)",
          "A geometry from its JSON object (a dict). Every field is required, unknown fields "
          "are rejected; ValueError names `source` and the field.")
      .def_static(
          "load", [](const std::string& path) { return LoadGeometry(path); }, nb::arg("path"),
          "Reads a geometry JSON file (errors name file, line and column).")
      .def(
          "to_json", [](const SlaveGeometry& g) { return JsonToPython(GeometryToJson(g)); },
          "The JSON object (dict) of docs/formats.md.")
      .def(
          "with_limits",
          [](const SlaveGeometry& g, const std::string& set) {
            SlaveGeometry out = g;
            if (set == "as_built") {
              ApplyLimitSet(LimitSet::kAsBuilt, &out);
            } else if (set == "next_generation") {
              ApplyLimitSet(LimitSet::kNextGeneration, &out);
            } else {
              throw std::invalid_argument(
                  fmt::format("limits '{}': expected as_built or next_generation", set));
            }
            return out;
          },
          nb::arg("limits"),
          "A copy with the yaw, roll and gross-rotation limits of thesis sec. 3.5: 'as_built' "
          "or 'next_generation'.")
      .def_prop_ro("wrist_to_tip", [](const SlaveGeometry& g) { return g.wrist_to_tip; },
                   "Wrist centre E to grasper tip T along -z_E (m).")
      .def("__copy__", [](const SlaveGeometry& g) { return g; })
      .def("__deepcopy__", [](const SlaveGeometry& g, nb::handle) { return g; }, nb::arg("memo"))
      .def("__getstate__", [](const SlaveGeometry& g) { return GeometryToJson(g).dump(); })
      .def("__setstate__", [](SlaveGeometry& g, const std::string& text) {
        new (&g) SlaveGeometry(GeometryFromJson(nlohmann::json::parse(text), "(pickle)"));
      });

  nb::list words;
  for (int k = 0; k <= static_cast<int>(Status::kSingular); ++k) {
    words.append(StatusWord(static_cast<Status>(k)));
  }
  m.attr("STATUS_WORDS") = nb::tuple(words);
  nb::list joint_names, pose_names;
  for (const char* c : kJointColumns) joint_names.append(c);
  for (const char* c : kPoseColumns) pose_names.append(c);
  m.attr("JOINT_COLUMNS") = nb::tuple(joint_names);
  m.attr("POSE_COLUMNS") = nb::tuple(pose_names);

  m.def("ik", &Ik, nb::arg("poses"), nb::arg("geometry") = nb::none(), nb::arg("exact") = false,
        nb::arg("check_limits") = true, nb::arg("normalize") = false, nb::arg("jobs") = 1,
        nb::arg("out") = nb::none(),
        "Closed-form inverse kinematics of `poses`, an (n, 7) float64 array of X_FE rows x, y, "
        "z (m), qw, qx, qy, qz (unit quaternion; off unit by more than 1e-6 is an error unless "
        "normalize). Returns (statuses, joints): uint8 status codes (n,) (STATUS_WORDS[code]) "
        "and an (n, 12) float64 array in JOINT_COLUMNS order (m, rad; NaN where the IK failed), "
        "exactly as `rtwin ik` writes them. exact: the lead-screw leg model. jobs: threads "
        "(0: all cores). out: optional (statuses, joints) arrays ((n,) uint8, (n, 12) float64, "
        "C-contiguous, writable) to fill instead of new ones (reusing them saves the page "
        "faults of fresh memory in repeated calls); they are returned. The GIL is released "
        "while it solves; bad input raises ValueError naming the first bad row (out may then "
        "be partly written).");
  m.def("fk", &Fk, nb::arg("joints"), nb::arg("geometry") = nb::none(), nb::arg("exact") = false,
        nb::arg("statuses") = nb::none(),
        "Newton forward kinematics from the actuated joints. `joints`: (n, 12) in JOINT_COLUMNS "
        "order (the output of ik) or (n, 6) l1, l2, l3, t6, m5, m6 (m, rad). `statuses` (the "
        "codes from ik) passes rows whose joints were not computed through. Returns "
        "(statuses, poses): (n,) uint8 and (n, 7) X_FE rows x, y, z, qw, qx, qy, qz (qw >= 0; "
        "NaN without a pose), as `rtwin fk`.");
  m.def("branches", &Branches, nb::arg("pose"), nb::arg("geometry") = nb::none(),
        nb::arg("exact") = false, nb::arg("check_limits") = true,
        "Every IK solution branch (up to 16) of one pose X_FE (7,): a list of dicts with "
        "status (word), joints (12,), branch (millirobot, t3, t12, t45 subproblem indices) and "
        "yaw_singular. The feasible default is the one ik returns.");
}

}  // namespace rtw::python
