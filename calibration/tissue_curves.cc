// Force-indentation curves: the phantom and generic readers, the thigh-skin law.
#include "rtwin/calibration/tissue.h"

#include <algorithm>
#include <cmath>
#include <istream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/input_file.h"
#include "rtwin/src/base/text.h"

namespace rtw::calibration {
namespace {

// "Cylinder Diameter: 50mm;" -> 0.05 (m).
std::optional<double> MetadataLength(const std::string& line, const std::string& key) {
  if (line.rfind(key, 0) != 0) return std::nullopt;
  std::string v = Trim(line.substr(key.size()));
  if (!v.empty() && v.back() == ';') v.pop_back();
  double scale = 1.0;
  if (v.size() > 2 && v.compare(v.size() - 2, 2, "mm") == 0) {
    scale = 1e-3;
    v.resize(v.size() - 2);
  } else if (v.size() > 1 && v.back() == 'm') {
    v.pop_back();
  }
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || !std::isfinite(x) || x <= 0) return std::nullopt;
  return x * scale;
}

// The phantom-database format: metadata lines, a header with
// "Compression (mm)" and "Load (N)", rows of numbers.
ForceCurve ReadPhantomCurve(const std::string& path, std::istream& in) {
  ForceCurve c;
  c.name = Stem(path);
  std::string line;
  int line_no = 0;
  int col_c = -1, col_f = -1, col_t = -1;
  std::vector<double> time;
  std::size_t width = 0;
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (Trim(line).empty()) continue;
    if (col_c < 0) {
      if (auto d = MetadataLength(line, "Cylinder Diameter:")) c.diameter = d;
      if (auto h = MetadataLength(line, "Cylinder Height:")) c.height = h;
      if (line.find("Compression (mm)") == std::string::npos) continue;
      std::size_t start = 0;
      while (true) {
        const std::size_t comma = line.find(',', start);
        header.push_back(Trim(line.substr(start, comma - start)));
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
      for (std::size_t k = 0; k < header.size(); ++k) {
        if (header[k] == "Compression (mm)") col_c = static_cast<int>(k);
        if (header[k] == "Load (N)") col_f = static_cast<int>(k);
        if (header[k] == "Time (s)") col_t = static_cast<int>(k);
      }
      if (col_f < 0) throw InputError(path, line_no, 0, "header has no column 'Load (N)'");
      width = header.size();
      continue;
    }
    std::vector<std::string> fields;
    std::vector<int> cols;
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      fields.push_back(Trim(line.substr(start, comma - start)));
      cols.push_back(static_cast<int>(start) + 1);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (fields.size() != width) {
      throw InputError(path, line_no, 1,
                       fmt::format("expected {} fields (as the header), found {}", width,
                                   fields.size()));
    }
    const auto number = [&](int k) {
      double x = 0;
      if (!ParseDecimal(fields[k], &x)) {
        throw InputError(path, line_no, cols[k],
                         fmt::format("column '{}': expected a number, got '{}'", Clip(header[k]),
                                     Clip(fields[k])));
      }
      return x;
    };
    c.displacement.push_back(1e-3 * number(col_c));
    c.force.push_back(number(col_f));
    if (col_t >= 0) time.push_back(number(col_t));
  }
  if (time.size() >= 2 && time.back() > time.front()) {
    c.rate = (c.displacement.back() - c.displacement.front()) / (time.back() - time.front());
  }
  if (col_c < 0) {
    throw InputError(path, 0, 0,
                     "no header with 'Compression (mm)' and 'Load (N)' (a phantom-database "
                     "file) and no '# ' comment header (a displacement,force CSV)");
  }
  return c;
}

ForceCurve ReadGenericCurve(const std::string& path, const std::string& text) {
  const CsvTable t = ParseCsv(text, path);
  ForceCurve c;
  c.name = Stem(path);
  for (const auto& [line, text] : t.comments) {
    const std::size_t colon = text.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = Trim(text.substr(0, colon));
    const std::string value = Trim(text.substr(colon + 1));
    if (key != "height" && key != "diameter") continue;
    double x = 0;
    if (!ParseDecimal(value, &x) || x <= 0) {
      throw InputError(path, line, 0, fmt::format("metadata '{}': expected a length > 0 (m)", key));
    }
    (key == "height" ? c.height : c.diameter) = x;
  }
  const int cd = t.RequireColumn("displacement");
  const int cf = t.RequireColumn("force");
  const int ct = t.FindColumn("time");
  std::vector<double> time;
  for (const CsvRow& row : t.rows) {
    c.displacement.push_back(t.Number(row, cd));
    c.force.push_back(t.Number(row, cf));
    if (ct >= 0) time.push_back(t.Number(row, ct));
  }
  if (time.size() >= 2 && time.back() > time.front()) {
    c.rate = (c.displacement.back() - c.displacement.front()) / (time.back() - time.front());
  }
  return c;
}

}  // namespace

ForceCurve ReadForceCurve(const std::string& path) {
  const std::string text = ReadInputFile(path, "force curve");
  const std::string first = text.substr(0, text.find('\n'));
  ForceCurve c;
  const std::string head = Trim(first);
  if (!head.empty() && head[0] == '#') {
    c = ReadGenericCurve(path, text);
  } else if (head.find("displacement") != std::string::npos) {
    c = ReadGenericCurve(path, text);
  } else {
    std::istringstream in(text);
    c = ReadPhantomCurve(path, in);
  }
  if (c.displacement.size() < 2) throw InputError(path, 0, 0, "the curve has fewer than 2 points");
  // Physical ranges: an indentation test moves at most a metre and pushes
  // with at most 100 kN; beyond that the numbers are not a tissue test (and
  // the fit's arithmetic would overflow).
  double max_d = 0, max_f = 0;
  for (std::size_t k = 0; k < c.displacement.size(); ++k) {
    if (!(std::abs(c.displacement[k]) <= kMaxCurveDisplacement)) {
      throw InputError(path, 0, 0,
                       fmt::format("point {}: displacement {:g} m is beyond {:g} m", k + 1,
                                   c.displacement[k], kMaxCurveDisplacement));
    }
    if (!(std::abs(c.force[k]) <= kMaxCurveForce)) {
      throw InputError(path, 0, 0,
                       fmt::format("point {}: force {:g} N is beyond {:g} N", k + 1, c.force[k],
                                   kMaxCurveForce));
    }
    max_d = std::max(max_d, c.displacement[k]);
    max_f = std::max(max_f, c.force[k]);
  }
  if (!(max_d > 0) || !(max_f > 0)) {
    throw InputError(path, 0, 0,
                     "the curve has no point with positive displacement and force: nothing "
                     "to fit (an all-zero curve?)");
  }
  // As the rig's --height and --diameter: from 1 mm (a smaller specimen's
  // nodes are lighter than MuJoCo allows) to 1 m.
  if (c.height && !(*c.height <= kMaxCurveDisplacement && *c.height >= 1e-3)) {
    throw InputError(path, 0, 0, fmt::format("metadata height: must be in [0.001, 1] m (got {:g})", *c.height));
  }
  if (c.diameter && !(*c.diameter <= kMaxCurveDisplacement && *c.diameter >= 1e-3)) {
    throw InputError(path, 0, 0, fmt::format("metadata diameter: must be in [0.001, 1] m (got {:g})", *c.diameter));
  }
  return c;
}

ForceCurve ThighSkinLaw(double max_depth, int n) {
  if (!(max_depth > 0) || max_depth >= 0.0383 || n < 2) {
    throw std::invalid_argument(
        "thigh-skin law: depth must be in (0, 38 mm) (the law has a pole at 38.4 mm), n >= 2");
  }
  ForceCurve c;
  c.name = "thigh_skin_law";
  for (int k = 1; k <= n; ++k) {
    const double x_mm = 1e3 * max_depth * k / n;
    c.displacement.push_back(1e-3 * x_mm);
    c.force.push_back(x_mm / (5.4398 - 0.1418 * x_mm));
  }
  return c;
}

}  // namespace rtw::calibration
