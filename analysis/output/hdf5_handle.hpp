#pragma once
// Small RAII helpers over the HDF5 C API, shared by the run file and the checkpoints.
#include <hdf5.h>

#include <string>
#include <utility>

namespace rheodem::hdf5 {

// Owns one HDF5 identifier; closes it with the matching H5?close so that an exception thrown
// half-way through an operation leaks nothing (H5Fclose refuses while objects are still open).
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer close) : id_(id), close_(close) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), close_(o.close_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      close_ = o.close_;
    }
    return *this;
  }
  ~Handle() { reset(); }

  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  // Closes now and returns HDF5's status, for callers that report a failed close.
  herr_t reset() {
    if (id_ < 0) return 0;
    return close_(std::exchange(id_, H5I_INVALID_HID));
  }
  // Forgets the id without closing it (used once MPI is gone and HDF5 can no longer close).
  void release() { id_ = H5I_INVALID_HID; }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer close_ = nullptr;
};

// HDF5 prints its whole error stack to stderr by default. Our exceptions carry a readable
// message instead, so printing is switched off while a RunFile call runs and restored after,
// leaving other users of HDF5 in the process unaffected.
class QuietHdf5Errors {
 public:
  QuietHdf5Errors() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5Errors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5Errors(const QuietHdf5Errors&) = delete;
  QuietHdf5Errors& operator=(const QuietHdf5Errors&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// The innermost entry of HDF5's error stack (where the failure was detected, e.g. the errno
// text of a failed open), then the stack is cleared for the next call.
inline std::string hdf5_error_detail() {
  std::string detail;
  auto first_only = [](unsigned n, const H5E_error2_t* e, void* out) -> herr_t {
    if (n == 0 && e->desc) *static_cast<std::string*>(out) = e->desc;
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, first_only, &detail);
  H5Eclear2(H5E_DEFAULT);
  return detail;
}

}  // namespace rheodem::hdf5
