#include "sweeps/sweep_table.hpp"

#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "analysis/output/steady_reader.hpp"

namespace rheodem {

std::size_t SweepTable::index(const std::string& name) const {
  for (std::size_t c = 0; c < names.size(); ++c)
    if (names[c] == name) return c;
  std::string all;
  for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
  throw std::runtime_error("table has no column '" + name + "' (columns: " + all + ")");
}

namespace {

// Numeric columns of the table, in order; each is computed from the point and its /steady.
struct ColumnDef {
  const char* name;
  double (*value)(const SweepPoint&, const SteadyAttributes&);
};

#define STEADY(key) [](const SweepPoint&, const SteadyAttributes& s) { return s.get(key); }
const ColumnDef kColumns[] = {
    {"w", [](const SweepPoint& p, const SteadyAttributes&) { return p.polydispersity; }},
    {"d", [](const SweepPoint& p, const SteadyAttributes&) { return p.mean_diameter; }},
    {"N", [](const SweepPoint& p, const SteadyAttributes&) { return static_cast<double>(p.particles); }},
    {"gammadot", [](const SweepPoint& p, const SteadyAttributes&) { return p.shear_rate; }},
    {"I_target", [](const SweepPoint& p, const SteadyAttributes&) { return p.inertial_number; }},
    {"I", STEADY("I")}, {"I_err", STEADY("I_err")},
    {"p_star_target", [](const SweepPoint& p, const SteadyAttributes&) { return p.p_star; }},
    {"p_star", STEADY("p_star")}, {"p_star_err", STEADY("p_star_err")},
    {"mu", STEADY("mu")}, {"mu_err", STEADY("mu_err")},
    {"mu_yy", STEADY("mu_yy")}, {"mu_yy_err", STEADY("mu_yy_err")},
    {"phi", STEADY("phi")}, {"phi_err", STEADY("phi_err")},
    {"C", STEADY("C")}, {"C_err", STEADY("C_err")},
    {"C_no_rattlers", STEADY("C_no_rattlers")}, {"C_no_rattlers_err", STEADY("C_no_rattlers_err")},
    {"rattler_fraction", STEADY("rattler_fraction")},
    {"sigma_yy_over_target", [](const SweepPoint&, const SteadyAttributes& s) { return s.get("sigma_yy") / s.get("sigma_yy_target"); }},
    {"strain_averaged", [](const SweepPoint&, const SteadyAttributes& s) { return s.get("window_end_strain") - s.get("window_start_strain"); }},
    {"reached", STEADY("reached")},
    {"shear_steps", STEADY("shear_steps")}, {"shear_seconds", STEADY("shear_seconds")},
};
#undef STEADY

std::string csv_number(double v) {
  if (std::isnan(v)) return "nan";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream s(line);
  std::string cell;
  while (std::getline(s, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

void check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error("HDF5: cannot " + what);
}

hid_t string_type(std::size_t length) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, length + 1);
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  return type;
}

void write_strings(hid_t group, const std::string& name, const std::vector<std::string>& values) {
  std::size_t width = 1;
  for (const auto& v : values) width = std::max(width, v.size());
  std::vector<char> buf(values.size() * (width + 1), '\0');
  for (std::size_t i = 0; i < values.size(); ++i) values[i].copy(buf.data() + i * (width + 1), values[i].size());
  const hsize_t n = values.size();
  const hid_t space = H5Screate_simple(1, &n, nullptr), type = string_type(width);
  const hid_t ds = H5Dcreate2(group, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (ds < 0) throw std::runtime_error("HDF5: cannot create dataset " + name);
  if (n > 0) check(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()), "write " + name);
  H5Dclose(ds);
  H5Tclose(type);
  H5Sclose(space);
}

std::vector<std::string> read_strings(hid_t group, const std::string& name) {
  const hid_t ds = H5Dopen2(group, name.c_str(), H5P_DEFAULT);
  if (ds < 0) throw std::runtime_error("HDF5: no dataset /table/" + name);
  const hid_t type = H5Dget_type(ds), space = H5Dget_space(ds);
  const std::size_t width = H5Tget_size(type);
  const hsize_t n = H5Sget_simple_extent_npoints(space);
  std::vector<char> buf(n * width + 1, '\0');
  if (n > 0) check(H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()), "read " + name);
  std::vector<std::string> out;
  for (hsize_t i = 0; i < n; ++i) out.emplace_back(buf.data() + i * width, strnlen(buf.data() + i * width, width));
  H5Sclose(space);
  H5Tclose(type);
  H5Dclose(ds);
  return out;
}

void write_string_attribute(hid_t obj, const std::string& name, const std::string& value) {
  const hid_t space = H5Screate(H5S_SCALAR), type = string_type(value.size());
  const hid_t a = H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  check(H5Awrite(a, type, value.c_str()), "write attribute " + name);
  H5Aclose(a);
  H5Tclose(type);
  H5Sclose(space);
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

SweepTable read_table_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open table '" + path + "'");
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = split_csv_line(line);
  if (header.size() < 3 || header[0] != "variant" || header[1] != "name")
    throw std::runtime_error("table '" + path + "': the header must start with variant,name (written by rheodem sweep collect)");
  SweepTable t;
  t.names.assign(header.begin() + 2, header.end());
  t.columns.resize(t.names.size());
  for (int row = 2; std::getline(in, line); ++row) {
    if (line.empty()) continue;
    const std::vector<std::string> cells = split_csv_line(line);
    if (cells.size() != header.size())
      throw std::runtime_error("table '" + path + "' line " + std::to_string(row) + ": " + std::to_string(cells.size()) +
                               " cells, the header has " + std::to_string(header.size()));
    t.variant.push_back(cells[0]);
    t.point.push_back(cells[1]);
    for (std::size_t c = 2; c < cells.size(); ++c) {
      char* end = nullptr;
      const double v = std::strtod(cells[c].c_str(), &end);
      if (end == cells[c].c_str() || *end != '\0')
        throw std::runtime_error("table '" + path + "' line " + std::to_string(row) + ", column " + header[c] +
                                 ": '" + cells[c] + "' is not a number");
      t.columns[c - 2].push_back(v);
    }
  }
  return t;
}

SweepTable read_table_hdf5(const std::string& path) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error("cannot open table '" + path + "' (HDF5)");
  SweepTable t;
  const hid_t g = H5Gopen2(f, "table", H5P_DEFAULT);
  if (g < 0) throw std::runtime_error("table '" + path + "' has no /table group");
  t.variant = read_strings(g, "variant");
  t.point = read_strings(g, "name");
  const std::vector<std::string> list = read_strings(g, "numeric_columns");
  for (const std::string& name : list) {
    const hid_t ds = H5Dopen2(g, name.c_str(), H5P_DEFAULT);
    if (ds < 0) throw std::runtime_error("table '" + path + "' lacks /table/" + name);
    std::vector<double> v(t.variant.size());
    if (!v.empty()) check(H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "read " + name);
    H5Dclose(ds);
    t.names.push_back(name);
    t.columns.push_back(std::move(v));
  }
  H5Gclose(g);
  H5Fclose(f);
  return t;
}

}  // namespace

namespace {

void append_row(SweepTable& to, const SweepTable& from, std::size_t r) {
  to.variant.push_back(from.variant[r]);
  to.point.push_back(from.point[r]);
  for (std::size_t c = 0; c < to.columns.size(); ++c) to.columns[c].push_back(from.columns[c][r]);
}

void check_same_columns(const SweepTable& a, const SweepTable& b, const std::string& what) {
  if (a.names != b.names)
    throw std::runtime_error(what + ": its columns (" + join(b.names) + ") differ from the table's (" + join(a.names) +
                             "); regenerate it with rheodem sweep collect");
}

std::size_t row_of(const SweepTable& t, const std::string& name) {
  for (std::size_t r = 0; r < t.rows(); ++r)
    if (t.point[r] == name) return r;
  return t.rows();
}

}  // namespace

SweepTable merge_tables(const SweepTable& base, const SweepTable& update) {
  check_same_columns(base, update, "the rows to merge");
  SweepTable out = base;
  for (std::size_t r = 0; r < update.rows(); ++r) {
    const std::size_t at = row_of(out, update.point[r]);
    if (at == out.rows()) {
      append_row(out, update, r);
      continue;
    }
    out.variant[at] = update.variant[r];
    for (std::size_t c = 0; c < out.columns.size(); ++c) out.columns[c][at] = update.columns[c][r];
  }
  return out;
}

SweepTable collect_sweep(const Sweep& sweep) {
  SweepTable t;
  for (const ColumnDef& c : kColumns) t.names.push_back(c.name);
  t.columns.resize(t.names.size());
  SweepTable kept;  // the committed table's rows, for the points that finished elsewhere
  bool any_tabled = false;
  for (const SweepPoint& p : sweep.points) any_tabled |= p.in_table;
  if (any_tabled) {
    kept = read_table(sweep.table);
    check_same_columns(t, kept, "table '" + sweep.table + "'");
  }
  for (const SweepPoint& p : sweep.points) {
    const auto steady = read_steady_attributes(p.run_file);
    if (!steady && p.in_table) {
      append_row(t, kept, row_of(kept, p.name));
      continue;
    }
    if (!steady) {
      (point_state(p) == PointState::failed ? t.failed : t.missing).push_back(p.name);
      continue;
    }
    t.variant.push_back(p.variant);
    t.point.push_back(p.name);
    for (std::size_t c = 0; c < t.names.size(); ++c) t.columns[c].push_back(kColumns[c].value(p, *steady));
  }
  return t;
}

void write_table_csv(const SweepTable& t, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write table '" + path + "'");
  out << "variant,name";
  for (const auto& n : t.names) out << "," << n;
  out << "\n";
  for (std::size_t r = 0; r < t.rows(); ++r) {
    out << t.variant[r] << "," << t.point[r];
    for (const auto& c : t.columns) out << "," << csv_number(c[r]);
    out << "\n";
  }
  if (!out) throw std::runtime_error("error writing table '" + path + "'");
}

void write_table_hdf5(const SweepTable& t, const std::string& path, const std::string& sweep_name) {
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error("cannot create table '" + path + "' (HDF5)");
  const hid_t g = H5Gcreate2(f, "table", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  write_string_attribute(g, "sweep", sweep_name);
  write_string_attribute(g, "missing_points", join(t.missing));
  write_string_attribute(g, "failed_points", join(t.failed));
  write_strings(g, "variant", t.variant);
  write_strings(g, "name", t.point);
  write_strings(g, "numeric_columns", t.names);
  const hsize_t n = t.rows();
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  for (std::size_t c = 0; c < t.names.size(); ++c) {
    const hid_t ds = H5Dcreate2(g, t.names[c].c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (n > 0) check(H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, t.columns[c].data()), "write " + t.names[c]);
    H5Dclose(ds);
  }
  H5Sclose(space);
  H5Gclose(g);
  H5Fclose(f);
}

SweepTable read_table(const std::string& path) {
  const bool csv = path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0;
  return csv ? read_table_csv(path) : read_table_hdf5(path);
}

}  // namespace rheodem
