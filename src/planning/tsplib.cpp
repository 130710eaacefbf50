// TSPLIB95 reader and TOUR writer.
#include "travexplorer/planning/tsplib.hpp"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

namespace travexplorer {

namespace {

constexpr int kMaxDimension = 10000;  // dense int64 matrix: 800 MB at the limit

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char ch) { return char(std::toupper(ch)); });
  return s;
}

bool is_keyword(const std::string& tok) {
  static const char* const kWords[] = {"NAME",
                                       "TYPE",
                                       "COMMENT",
                                       "DIMENSION",
                                       "CAPACITY",
                                       "EDGE_WEIGHT_TYPE",
                                       "EDGE_WEIGHT_FORMAT",
                                       "EDGE_DATA_FORMAT",
                                       "NODE_COORD_TYPE",
                                       "DISPLAY_DATA_TYPE",
                                       "NODE_COORD_SECTION",
                                       "EDGE_WEIGHT_SECTION",
                                       "DISPLAY_DATA_SECTION",
                                       "FIXED_EDGES_SECTION",
                                       "TOUR_SECTION",
                                       "DEPOT_SECTION",
                                       "DEMAND_SECTION",
                                       "EDGE_DATA_SECTION",
                                       "EOF"};
  std::string key = upper(tok);
  if (const auto colon = key.find(':'); colon != std::string::npos) key = key.substr(0, colon);
  for (const char* w : kWords)
    if (key == w) return true;
  return false;
}

/// Token cursor over the lines of the file (line numbers are 1-based).
class Cursor {
 public:
  Cursor(std::vector<std::string> lines, std::string source) : lines_(std::move(lines)), source_(std::move(source)) {}

  const std::string& source() const { return source_; }

  /// Skips whitespace (and line ends); false at end of file.
  bool skip_space() {
    while (line_ < lines_.size()) {
      const std::string& l = lines_[line_];
      while (col_ < l.size() && std::isspace(static_cast<unsigned char>(l[col_]))) ++col_;
      if (col_ < l.size()) return true;
      ++line_;
      col_ = 0;
    }
    return false;
  }
  int line_no() const { return int(std::min(line_, lines_.size() ? lines_.size() - 1 : 0)) + 1; }
  bool at_end() { return !skip_space(); }

  /// The next whitespace-separated token without consuming it ("" at EOF).
  std::string peek() {
    if (!skip_space()) return "";
    const std::string& l = lines_[line_];
    size_t e = col_;
    while (e < l.size() && !std::isspace(static_cast<unsigned char>(l[e]))) ++e;
    return l.substr(col_, e - col_);
  }
  std::string next() {
    std::string tok = peek();
    col_ += tok.size();
    return tok;
  }
  /// The rest of the current line (trimmed), consumed.
  std::string rest_of_line() {
    if (!skip_space()) return "";
    std::string r = trim(lines_[line_].substr(col_));
    ++line_;
    col_ = 0;
    return r;
  }

  [[noreturn]] void fail(const std::string& field, const std::string& msg) {
    throw InputError(source_, line_no(), field, msg);
  }
  [[noreturn]] void fail_at(int line, const std::string& field, const std::string& msg) {
    throw InputError(source_, line, field, msg);
  }

 private:
  std::vector<std::string> lines_;
  std::string source_;
  size_t line_ = 0, col_ = 0;
};

bool parse_int64(const std::string& tok, int64_t& out) {
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (b != e && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, out);
  if (ec == std::errc() && p == e) return true;
  double d = 0;
  auto [p2, ec2] = std::from_chars(b, e, d);
  if (ec2 == std::errc() && p2 == e && std::isfinite(d) && d == std::floor(d) && std::abs(d) < 9e18) {
    out = int64_t(d);
    return true;
  }
  return false;
}

bool parse_double(const std::string& tok, double& out) {
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (b != e && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && p == e && std::isfinite(out);
}

int64_t nint(double x) { return int64_t(std::floor(x + 0.5)); }

/// TSPLIB95 GEO: coordinates DDD.MM (degrees, minutes) to radians.
double geo_radians(double x) {
  constexpr double kPi = 3.141592;  // the value TSPLIB95 prescribes
  const double deg = std::trunc(x);
  const double min = x - deg;
  return kPi * (deg + 5.0 * min / 3.0) / 180.0;
}

}  // namespace

TsplibProblem parse_tsplib(std::istream& in, const std::string& source) {
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(std::move(l));
  Cursor cur(std::move(lines), source);

  TsplibProblem prob;
  int dimension = -1;
  int dimension_line = 0;
  std::string weight_type, weight_format;
  int weight_type_line = 0;
  bool have_weights = false, have_coords = false;
  std::vector<int64_t> weights;
  std::vector<double> xs, ys;

  auto need_dimension = [&](const char* section) {
    if (dimension < 0) cur.fail(section, "DIMENSION must be given before this section");
  };

  while (!cur.at_end()) {
    const int line = cur.line_no();
    std::string tok = cur.peek();
    if (!is_keyword(tok)) {
      int64_t dummy = 0;
      if (parse_int64(tok, dummy))
        cur.fail("", "unexpected number '" + tok + "' (expected a keyword or EOF)" +
                         (have_weights || have_coords ? "; the section has more entries than DIMENSION " +
                                                            std::to_string(dimension) + " implies"
                                                      : ""));
      cur.fail("", "unknown keyword '" + tok + "'");
    }
    // "KEY : value", "KEY: value", "KEY :value" or a bare "KEY".
    std::string head = cur.rest_of_line();
    std::string key, value;
    {
      const auto colon = head.find(':');
      if (colon != std::string::npos) {
        key = upper(trim(head.substr(0, colon)));
        value = trim(head.substr(colon + 1));
      } else {
        const auto sp = head.find_first_of(" \t");
        key = upper(head.substr(0, sp));
        value = sp == std::string::npos ? "" : trim(head.substr(sp));
      }
    }
    if (key == "EOF") break;
    if (key == "NAME") {
      prob.name = value;
    } else if (key == "COMMENT") {
      prob.comment += (prob.comment.empty() ? "" : "; ") + value;
    } else if (key == "TYPE") {
      const std::string t = upper(value);
      if (t != "ATSP" && t != "TSP")
        cur.fail_at(line, "TYPE", "unsupported TYPE '" + value + "' (expected ATSP or TSP)");
      prob.type = t;
    } else if (key == "DIMENSION") {
      int64_t d = 0;
      if (!parse_int64(value, d) || d < 1)
        cur.fail_at(line, "DIMENSION", "expected a positive integer, got '" + value + "'");
      if (d > kMaxDimension)
        cur.fail_at(line, "DIMENSION",
                    "DIMENSION " + value + " exceeds the supported " + std::to_string(kMaxDimension));
      dimension = int(d);
      dimension_line = line;
    } else if (key == "EDGE_WEIGHT_TYPE") {
      weight_type = upper(value);
      weight_type_line = line;
      if (weight_type != "EXPLICIT" && weight_type != "EUC_2D" && weight_type != "CEIL_2D" && weight_type != "ATT" &&
          weight_type != "GEO")
        cur.fail_at(line, "EDGE_WEIGHT_TYPE",
                    "unknown EDGE_WEIGHT_TYPE '" + value + "' (expected EXPLICIT, EUC_2D, CEIL_2D, ATT or GEO)");
    } else if (key == "EDGE_WEIGHT_FORMAT") {
      weight_format = upper(value);
      static const char* const kFormats[] = {"FULL_MATRIX",    "UPPER_ROW", "LOWER_ROW", "UPPER_DIAG_ROW",
                                             "LOWER_DIAG_ROW", "UPPER_COL", "LOWER_COL", "UPPER_DIAG_COL",
                                             "LOWER_DIAG_COL", "FUNCTION"};
      if (std::none_of(std::begin(kFormats), std::end(kFormats), [&](const char* f) { return weight_format == f; }))
        cur.fail_at(line, "EDGE_WEIGHT_FORMAT",
                    "unknown EDGE_WEIGHT_FORMAT '" + value +
                        "' (expected FULL_MATRIX, UPPER_ROW, LOWER_ROW, UPPER_DIAG_ROW or "
                        "LOWER_DIAG_ROW)");
    } else if (key == "NODE_COORD_TYPE") {
      const std::string t = upper(value);
      if (t != "TWOD_COORDS" && t != "NO_COORDS")
        cur.fail_at(line, "NODE_COORD_TYPE", "unsupported '" + value + "' (expected TWOD_COORDS)");
    } else if (key == "CAPACITY" || key == "DISPLAY_DATA_TYPE") {
      // Irrelevant for the TSP.
    } else if (key == "EDGE_DATA_FORMAT" || key == "EDGE_DATA_SECTION" || key == "FIXED_EDGES_SECTION" ||
               key == "DEPOT_SECTION" || key == "DEMAND_SECTION" || key == "TOUR_SECTION") {
      cur.fail_at(line, key, "section not supported for a TSP/ATSP cost matrix");
    } else if (key == "EDGE_WEIGHT_SECTION") {
      need_dimension("EDGE_WEIGHT_SECTION");
      if (weight_type.empty()) cur.fail_at(line, "EDGE_WEIGHT_SECTION", "EDGE_WEIGHT_TYPE must be given first");
      if (weight_type != "EXPLICIT")
        cur.fail_at(line, "EDGE_WEIGHT_SECTION", "EDGE_WEIGHT_SECTION given but EDGE_WEIGHT_TYPE is " + weight_type);
      if (weight_format.empty() || weight_format == "FUNCTION")
        cur.fail_at(line, "EDGE_WEIGHT_FORMAT", "EXPLICIT weights need an EDGE_WEIGHT_FORMAT");
      const int64_t n = dimension;
      int64_t count = n * n;
      if (weight_format == "UPPER_ROW" || weight_format == "LOWER_ROW" || weight_format == "UPPER_COL" ||
          weight_format == "LOWER_COL")
        count = n * (n - 1) / 2;
      else if (weight_format != "FULL_MATRIX")
        count = n * (n + 1) / 2;
      weights.clear();
      weights.reserve(size_t(count));
      for (int64_t r = 0; r < count; ++r) {
        if (cur.at_end() || is_keyword(cur.peek()))
          cur.fail("EDGE_WEIGHT_SECTION", "expected " + std::to_string(count) + " weights for DIMENSION " +
                                              std::to_string(dimension) + " (" + weight_format + "), found only " +
                                              std::to_string(r) + " (short matrix or wrong DIMENSION)");
        const int tok_line = cur.line_no();
        const std::string t = cur.next();
        int64_t v = 0;
        if (!parse_int64(t, v))
          cur.fail_at(tok_line, "EDGE_WEIGHT_SECTION", "expected an integer weight, got '" + t + "'");
        weights.push_back(v);
      }
      have_weights = true;
    } else if (key == "NODE_COORD_SECTION") {
      need_dimension("NODE_COORD_SECTION");
      xs.assign(size_t(dimension), std::numeric_limits<double>::quiet_NaN());
      ys = xs;
      for (int r = 0; r < dimension; ++r) {
        if (cur.at_end() || is_keyword(cur.peek()))
          cur.fail("NODE_COORD_SECTION",
                   "expected " + std::to_string(dimension) + " nodes for DIMENSION, found only " + std::to_string(r));
        const int tok_line = cur.line_no();
        const std::string id_tok = cur.next();
        int64_t id = 0;
        if (!parse_int64(id_tok, id))
          cur.fail_at(tok_line, "NODE_COORD_SECTION", "expected a node id, got '" + id_tok + "'");
        if (id < 1 || id > dimension)
          cur.fail_at(tok_line, "NODE_COORD_SECTION", "node id " + id_tok + " outside 1.." + std::to_string(dimension));
        if (!std::isnan(xs[size_t(id - 1)]))
          cur.fail_at(tok_line, "NODE_COORD_SECTION", "node id " + id_tok + " given twice");
        double xy[2];
        for (double& v : xy) {
          const int l2 = cur.line_no();
          const std::string t = cur.at_end() ? std::string() : cur.next();
          if (!parse_double(t, v)) cur.fail_at(l2, "NODE_COORD_SECTION", "expected a coordinate, got '" + t + "'");
          // Distances must stay within the solver's +-2^40 cost range (and
          // their rounding to int64 defined): |x|, |y| <= 1e11.
          if (std::abs(v) > 1e11) cur.fail_at(l2, "NODE_COORD_SECTION", "coordinate " + t + " is beyond +-1e11");
        }
        xs[size_t(id - 1)] = xy[0];
        ys[size_t(id - 1)] = xy[1];
      }
      have_coords = true;
    } else if (key == "DISPLAY_DATA_SECTION") {
      need_dimension("DISPLAY_DATA_SECTION");
      for (int r = 0; r < 3 * dimension && !cur.at_end() && !is_keyword(cur.peek()); ++r) cur.next();
    }
  }

  const int end_line = cur.line_no();
  if (prob.type.empty()) cur.fail_at(end_line, "TYPE", "missing TYPE (expected ATSP or TSP)");
  if (dimension < 0) cur.fail_at(end_line, "DIMENSION", "missing DIMENSION");
  if (weight_type.empty()) cur.fail_at(end_line, "EDGE_WEIGHT_TYPE", "missing EDGE_WEIGHT_TYPE");
  const int n = dimension;
  prob.costs = CostMatrix(n, 0);
  if (weight_type == "EXPLICIT") {
    if (!have_weights) cur.fail_at(end_line, "EDGE_WEIGHT_SECTION", "missing EDGE_WEIGHT_SECTION");
    const std::string& f = weight_format;
    size_t k = 0;
    auto set_sym = [&](int i, int j) {
      prob.costs(i, j) = weights[k];
      prob.costs(j, i) = weights[k];
      ++k;
    };
    if (f == "FULL_MATRIX") {
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) prob.costs(i, j) = weights[k++];
    } else if (f == "UPPER_ROW" || f == "LOWER_COL") {
      for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j) set_sym(i, j);
    } else if (f == "LOWER_ROW" || f == "UPPER_COL") {
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < i; ++j) set_sym(i, j);
    } else if (f == "UPPER_DIAG_ROW" || f == "LOWER_DIAG_COL") {
      for (int i = 0; i < n; ++i)
        for (int j = i; j < n; ++j) set_sym(i, j);
    } else {  // LOWER_DIAG_ROW, UPPER_DIAG_COL
      for (int i = 0; i < n; ++i)
        for (int j = 0; j <= i; ++j) set_sym(i, j);
    }
    (void)dimension_line;
  } else {
    if (!have_coords)
      cur.fail_at(weight_type_line, "NODE_COORD_SECTION",
                  "EDGE_WEIGHT_TYPE " + weight_type + " needs a NODE_COORD_SECTION");
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        if (i == j) continue;
        const double dx = xs[i] - xs[j], dy = ys[i] - ys[j];
        int64_t d = 0;
        if (weight_type == "EUC_2D") {
          d = nint(std::sqrt(dx * dx + dy * dy));
        } else if (weight_type == "CEIL_2D") {
          d = int64_t(std::ceil(std::sqrt(dx * dx + dy * dy)));
        } else if (weight_type == "ATT") {
          const double r = std::sqrt((dx * dx + dy * dy) / 10.0);
          const int64_t t = nint(r);
          d = double(t) < r ? t + 1 : t;
        } else {  // GEO
          constexpr double kRadius = 6378.388;
          const double lat_i = geo_radians(xs[i]), lon_i = geo_radians(ys[i]);
          const double lat_j = geo_radians(xs[j]), lon_j = geo_radians(ys[j]);
          const double q1 = std::cos(lon_i - lon_j), q2 = std::cos(lat_i - lat_j), q3 = std::cos(lat_i + lat_j);
          const double a = std::clamp(0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3), -1.0, 1.0);
          d = int64_t(kRadius * std::acos(a) + 1.0);
        }
        prob.costs(i, j) = d;
      }
  }
  for (int i = 0; i < n; ++i) prob.costs(i, i) = 0;  // diagonal placeholders are not arcs
  return prob;
}

TsplibProblem read_tsplib(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open file");
  return parse_tsplib(in, path);
}

void write_tsplib_tour(const std::string& path, const std::string& name, std::span<const int> tour, int64_t length) {
  std::ostringstream text;
  text << "NAME : " << name << ".tour\n"
       << "COMMENT : Length = " << length << "\n"
       << "TYPE : TOUR\n"
       << "DIMENSION : " << tour.size() << "\n"
       << "TOUR_SECTION\n";
  for (int v : tour) text << v + 1 << "\n";
  text << "-1\nEOF\n";
  const std::string data = text.str();

  const std::filesystem::path target(path);
  std::filesystem::path dir = target.parent_path();
  if (dir.empty()) dir = ".";
  std::string tmpl = (dir / ("." + target.filename().string() + ".XXXXXX")).string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  const int fd = ::mkstemp(buf.data());
  if (fd < 0) throw InputError(path, 0, "", "cannot create a temporary file in " + dir.string());
  const std::string tmp_path(buf.data());
  bool ok = true;
  size_t off = 0;
  while (ok && off < data.size()) {
    const ssize_t w = ::write(fd, data.data() + off, data.size() - off);
    if (w <= 0)
      ok = false;
    else
      off += size_t(w);
  }
  if (::fsync(fd) != 0) ok = false;
  if (::close(fd) != 0) ok = false;
  std::error_code ec;
  if (ok) {
    std::filesystem::permissions(tmp_path,
                                 std::filesystem::perms::owner_read | std::filesystem::perms::owner_write |
                                     std::filesystem::perms::group_read | std::filesystem::perms::others_read,
                                 ec);
    std::filesystem::rename(tmp_path, target, ec);
    if (ec) ok = false;
  }
  if (!ok) {
    std::filesystem::remove(tmp_path, ec);
    throw InputError(path, 0, "", "cannot write the tour file");
  }
}

}  // namespace travexplorer
