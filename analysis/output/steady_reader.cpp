#include "analysis/output/steady_reader.hpp"

#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <vector>

namespace rheodem {

double SteadyAttributes::get(const std::string& key) const {
  auto it = numbers.find(key);
  return it == numbers.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
}

namespace {

herr_t read_one_attribute(hid_t group, const char* name, const H5A_info_t*, void* out) {
  auto& s = *static_cast<SteadyAttributes*>(out);
  const hid_t a = H5Aopen(group, name, H5P_DEFAULT);
  if (a < 0) return 0;
  const hid_t type = H5Aget_type(a);
  if (H5Tget_class(type) == H5T_FLOAT || H5Tget_class(type) == H5T_INTEGER) {
    double v = 0;
    if (H5Aread(a, H5T_NATIVE_DOUBLE, &v) >= 0) s.numbers[name] = v;
  } else if (H5Tget_class(type) == H5T_STRING && !H5Tis_variable_str(type)) {
    std::vector<char> buf(H5Tget_size(type) + 1, '\0');
    if (H5Aread(a, type, buf.data()) >= 0) s.strings[name] = std::string(buf.data());
  }
  H5Tclose(type);
  H5Aclose(a);
  return 0;
}

}  // namespace

std::optional<SteadyAttributes> read_steady_attributes(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  H5E_auto2_t old_func;
  void* old_data;
  H5Eget_auto2(H5E_DEFAULT, &old_func, &old_data);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // a half-written file is an answer, not an error
  std::optional<SteadyAttributes> result;
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f >= 0) {
    if (H5Lexists(f, "steady", H5P_DEFAULT) > 0) {
      const hid_t g = H5Gopen2(f, "steady", H5P_DEFAULT);
      if (g >= 0) {
        SteadyAttributes s;
        hsize_t idx = 0;
        H5Aiterate2(g, H5_INDEX_NAME, H5_ITER_INC, &idx, read_one_attribute, &s);
        if (!s.numbers.empty()) result = std::move(s);
        H5Gclose(g);
      }
    }
    H5Fclose(f);
  }
  H5Eset_auto2(H5E_DEFAULT, old_func, old_data);
  return result;
}

}  // namespace rheodem
