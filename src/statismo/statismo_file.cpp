// Statismo / Scalismo .h5 model files through the HDF5 C API (layout: statismo_file.h).
#include "statismo/statismo_file.h"

#include <hdf5.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "core/file_io.h"
#include "core/result.h"

namespace ssm::statismo {
namespace {

using model::ModelContents;

// Debian's libhdf5 (serial) has no thread-safety: one call at a time through this unit.
std::mutex& hdf5_mutex() {
  static std::mutex mutex;
  return mutex;
}

// No HDF5 diagnostics on stderr: every failure becomes a Diagnostics message instead.
void silence_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

// An HDF5 identifier closed on scope exit.
class Id {
 public:
  using Closer = herr_t (*)(hid_t);
  Id() = default;
  Id(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  Id(Id&& other) noexcept : id_(other.id_), closer_(other.closer_) { other.id_ = -1; }
  Id& operator=(Id&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = other.id_;
      closer_ = other.closer_;
      other.id_ = -1;
    }
    return *this;
  }
  ~Id() { reset(); }
  void reset() {
    if (id_ >= 0 && closer_ != nullptr) {
      closer_(id_);
    }
    id_ = -1;
  }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

herr_t keep_innermost(unsigned index, const H5E_error2_t* error, void* data) {
  if (index == 0 && error != nullptr && error->desc != nullptr) {
    *static_cast<std::string*>(data) = error->desc;
  }
  return 0;
}

// The innermost message of HDF5's error stack (the most specific one), then the stack cleared.
std::string hdf5_error() {
  std::string text;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, keep_innermost, &text);
  H5Eclear2(H5E_DEFAULT);
  return text.empty() ? std::string("no detail") : text;
}

// ---- Limits (the .ssm limits, plus what a string may take) ------------------------------------

constexpr uint64_t kMaxStringBytes = uint64_t{1} << 20;
constexpr uint64_t kMaxStringListBytes = uint64_t{64} << 20;
// A chunked (possibly compressed) dataset may declare at most this many times its stored bytes
// (zlib's best ratio is about 1032:1), so a small file cannot make us allocate gigabytes.
constexpr uint64_t kMaxCompressionRatio = 1100;

const char* kRepresenterName = "itkStandardMeshRepresenter";
// The name HDF5 gives its in-memory images: a path that exists on no Linux system.
const char* kImageName = "/proc/self/ssmkit-statismo-image.h5";

// ---- Reading -----------------------------------------------------------------------------------

struct Reader {
  hid_t file = -1;
  const char* name = "";
  Diagnostics& diag;
};

struct Shape {
  int rank = 0;  // 0 = scalar
  hsize_t dims[2] = {1, 1};
  uint64_t elements = 1;
};

const char* class_name(H5T_class_t type_class) {
  switch (type_class) {
    case H5T_INTEGER: return "integer";
    case H5T_FLOAT: return "floating-point";
    case H5T_STRING: return "string";
    case H5T_COMPOUND: return "compound";
    case H5T_ARRAY: return "array";
    case H5T_ENUM: return "enum";
    case H5T_VLEN: return "variable-length";
    case H5T_OPAQUE: return "opaque";
    case H5T_REFERENCE: return "reference";
    case H5T_BITFIELD: return "bitfield";
    case H5T_TIME: return "time";
    default: return "unknown";
  }
}

enum class Link { kPresent, kMissing, kBroken };

// Whether every component of the absolute `path` exists (H5Lexists needs the parents). kBroken:
// HDF5 failed looking (a damaged or truncated file); `detail` then holds its message.
Link find_link(hid_t file, const char* path, std::string* detail) {
  const std::string full(path);
  size_t at = 1;
  while (at <= full.size()) {
    const size_t slash = full.find('/', at);
    const size_t end = slash == std::string::npos ? full.size() : slash;
    const htri_t found = H5Lexists(file, full.substr(0, end).c_str(), H5P_DEFAULT);
    if (found < 0) {
      *detail = hdf5_error();
      return Link::kBroken;
    }
    if (found == 0) {
      return Link::kMissing;
    }
    at = end + 1;
  }
  return Link::kPresent;
}

bool exists(hid_t file, const char* path) {
  std::string detail;
  return find_link(file, path, &detail) == Link::kPresent;
}

Status require_link(Reader& r, const char* path, const char* kind) {
  std::string detail;
  switch (find_link(r.file, path, &detail)) {
    case Link::kPresent: return Status::kOk;
    case Link::kMissing:
      return r.diag.fail(Status::kMalformed, "%s: %s%s is missing", r.name, kind, path);
    case Link::kBroken: break;
  }
  return r.diag.fail(Status::kMalformed,
                     "%s: %s%s cannot be looked up (HDF5: %s; the file is damaged or truncated)",
                     r.name, kind, path, detail.c_str());
}

// The shape of a dataspace (scalar or simple rank 1..2); `what` names the item in messages.
Status space_shape(Reader& r, hid_t space, const char* what, int max_rank, Shape* shape) {
  const H5S_class_t space_class = H5Sget_simple_extent_type(space);
  if (space_class == H5S_SCALAR) {
    *shape = Shape{};
    return Status::kOk;
  }
  if (space_class != H5S_SIMPLE) {
    return r.diag.fail(Status::kMalformed, "%s: %s has an empty (null) dataspace", r.name, what);
  }
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 1 || rank > max_rank) {
    return r.diag.fail(Status::kMalformed, "%s: %s has rank %d, expected at most %d", r.name, what,
                       rank, max_rank);
  }
  hsize_t dims[H5S_MAX_RANK] = {};
  H5Sget_simple_extent_dims(space, dims, nullptr);
  shape->rank = rank;
  shape->elements = 1;
  for (int i = 0; i < rank; ++i) {
    // Each dimension <= 2^40 keeps the product of two below 2^80 / 2^40 checks exact below.
    if (dims[i] > (hsize_t{1} << 40)) {
      return r.diag.fail(Status::kMalformed, "%s: %s declares dimension %d of %llu: absurd", r.name,
                         what, i, static_cast<unsigned long long>(dims[i]));
    }
    shape->dims[i] = dims[i];
    if (shape->elements != 0 && dims[i] > (uint64_t{1} << 40) / shape->elements) {
      return r.diag.fail(Status::kMalformed, "%s: %s declares more than 2^40 elements", r.name,
                         what);
    }
    shape->elements *= dims[i];
  }
  return Status::kOk;
}

// A dataset ready to read: its type's class checked, its shape known, and its declared size
// backed by stored bytes (so no allocation follows from an unchecked header count).
struct Dataset {
  Id id;
  Id type;
  Shape shape;
};

Status open_dataset(Reader& r, const char* path, H5T_class_t expected_class, int max_rank,
                    Dataset* out) {
  SSM_TRY(require_link(r, path, ""));
  {
    Id object(H5Oopen(r.file, path, H5P_DEFAULT), H5Oclose);
    if (!object.valid()) {
      const std::string detail = hdf5_error();
      return r.diag.fail(Status::kMalformed,
                         "%s: %s cannot be opened (HDF5: %s; the file is damaged or truncated)",
                         r.name, path, detail.c_str());
    }
    if (H5Iget_type(object.get()) != H5I_DATASET) {
      return r.diag.fail(Status::kMalformed, "%s: %s is not a dataset", r.name, path);
    }
  }
  out->id = Id(H5Dopen2(r.file, path, H5P_DEFAULT), H5Dclose);
  if (!out->id.valid()) {
    const std::string detail = hdf5_error();
    return r.diag.fail(Status::kMalformed, "%s: %s cannot be opened as a dataset (HDF5: %s)",
                       r.name, path, detail.c_str());
  }
  out->type = Id(H5Dget_type(out->id.get()), H5Tclose);
  const H5T_class_t type_class = out->type.valid() ? H5Tget_class(out->type.get()) : H5T_NO_CLASS;
  if (type_class != expected_class) {
    H5Eclear2(H5E_DEFAULT);
    return r.diag.fail(Status::kMalformed, "%s: %s is of %s type, expected %s", r.name, path,
                       class_name(type_class), class_name(expected_class));
  }
  Id space(H5Dget_space(out->id.get()), H5Sclose);
  if (!space.valid()) {
    const std::string detail = hdf5_error();
    return r.diag.fail(Status::kMalformed, "%s: %s has no readable dataspace (HDF5: %s)", r.name,
                       path, detail.c_str());
  }
  SSM_TRY(space_shape(r, space.get(), path, max_rank, &out->shape));

  const uint64_t element_size = H5Tget_size(out->type.get());
  const uint64_t declared = out->shape.elements * element_size;  // < 2^40 * 2^20
  if (element_size == 0 || element_size > kMaxStringBytes) {
    return r.diag.fail(Status::kMalformed, "%s: %s has elements of %llu bytes", r.name, path,
                       static_cast<unsigned long long>(element_size));
  }
  Id plist(H5Dget_create_plist(out->id.get()), H5Pclose);
  const H5D_layout_t layout = plist.valid() ? H5Pget_layout(plist.get()) : H5D_LAYOUT_ERROR;
  const uint64_t stored = H5Dget_storage_size(out->id.get());
  H5Eclear2(H5E_DEFAULT);
  if (declared == 0) {
    return Status::kOk;
  }
  if (layout == H5D_CONTIGUOUS || layout == H5D_COMPACT) {
    if (stored != declared) {
      return r.diag.fail(
          Status::kMalformed, "%s: %s declares %llu bytes of data but the file stores %llu", r.name,
          path, static_cast<unsigned long long>(declared), static_cast<unsigned long long>(stored));
    }
  } else if (layout == H5D_CHUNKED) {
    if (stored == 0) {
      return r.diag.fail(Status::kMalformed, "%s: %s declares %llu bytes of data but stores none",
                         r.name, path, static_cast<unsigned long long>(declared));
    }
    if (declared / kMaxCompressionRatio > stored) {
      return r.diag.fail(Status::kMalformed,
                         "%s: %s declares %llu bytes of data, more than its %llu stored bytes "
                         "can hold",
                         r.name, path, static_cast<unsigned long long>(declared),
                         static_cast<unsigned long long>(stored));
    }
  } else {
    return r.diag.fail(Status::kMalformed, "%s: %s has a storage layout ssmkit does not read",
                       r.name, path);
  }
  return Status::kOk;
}

Status read_all(Reader& r, const Dataset& dataset, const char* path, hid_t memory_type,
                void* data) {
  if (dataset.shape.elements == 0) {
    return Status::kOk;
  }
  if (H5Dread(dataset.id.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    const std::string detail = hdf5_error();
    return r.diag.fail(Status::kMalformed, "%s: %s cannot be read (HDF5: %s)", r.name, path,
                       detail.c_str());
  }
  return Status::kOk;
}

std::string shape_text(const Shape& shape) {
  if (shape.rank == 0) {
    return "a scalar";
  }
  std::string text = "{";
  for (int i = 0; i < shape.rank; ++i) {
    text += (i > 0 ? ", " : "") + std::to_string(shape.dims[i]);
  }
  return text + "}";
}

// A dataset of class `type_class` and exactly `rank` dimensions, read as `memory_type` (HDF5
// converts: float64 to float32, integers to int64 with clipping).
template <typename T>
Status read_ranked(Reader& r, const char* path, int rank, H5T_class_t type_class, hid_t memory_type,
                   std::vector<T>* values, Shape* shape) {
  Dataset dataset;
  SSM_TRY(open_dataset(r, path, type_class, 2, &dataset));
  if (dataset.shape.rank != rank) {
    return r.diag.fail(Status::kMalformed, "%s: %s is %s, expected rank %d", r.name, path,
                       shape_text(dataset.shape).c_str(), rank);
  }
  *shape = dataset.shape;
  values->assign(static_cast<size_t>(dataset.shape.elements), T{0});
  return read_all(r, dataset, path, memory_type, values->data());
}

// A float dataset of exactly `rank` dimensions, read as float32; every value finite.
Status read_floats(Reader& r, const char* path, int rank, std::vector<float>* values,
                   Shape* shape) {
  SSM_TRY(read_ranked(r, path, rank, H5T_FLOAT, H5T_NATIVE_FLOAT, values, shape));
  for (size_t i = 0; i < values->size(); ++i) {
    if (!std::isfinite((*values)[i])) {
      return r.diag.fail(Status::kNonFinite, "%s: %s[%zu] is %g (not finite)", r.name, path, i,
                         static_cast<double>((*values)[i]));
    }
  }
  return Status::kOk;
}

// An integer dataset of exactly `rank` dimensions, read as int64 (values beyond int64 clip).
Status read_integers(Reader& r, const char* path, int rank, std::vector<int64_t>* values,
                     Shape* shape) {
  return read_ranked(r, path, rank, H5T_INTEGER, H5T_NATIVE_INT64, values, shape);
}

// One number, stored as a scalar or as a {1} array.
Status read_single_integer(Reader& r, const char* path, int64_t* value) {
  Dataset dataset;
  SSM_TRY(open_dataset(r, path, H5T_INTEGER, 1, &dataset));
  if (dataset.shape.elements != 1) {
    return r.diag.fail(Status::kMalformed, "%s: %s is %s, expected one integer", r.name, path,
                       shape_text(dataset.shape).c_str());
  }
  return read_all(r, dataset, path, H5T_NATIVE_INT64, value);
}

Status read_single_double(Reader& r, const char* path, double* value) {
  Dataset dataset;
  SSM_TRY(open_dataset(r, path, H5T_FLOAT, 1, &dataset));
  if (dataset.shape.elements != 1) {
    return r.diag.fail(Status::kMalformed, "%s: %s is %s, expected one number", r.name, path,
                       shape_text(dataset.shape).c_str());
  }
  SSM_TRY(read_all(r, dataset, path, H5T_NATIVE_DOUBLE, value));
  if (!std::isfinite(*value)) {
    return r.diag.fail(Status::kNonFinite, "%s: %s is %g (not finite)", r.name, path, *value);
  }
  return Status::kOk;
}

// A memory string type matching `file_type`'s character set: fixed `size` bytes, NUL-terminated.
Id fixed_string_type(hid_t file_type, size_t size) {
  Id memory(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(memory.get(), size);
  H5Tset_strpad(memory.get(), H5T_STR_NULLTERM);
  H5Tset_cset(memory.get(), H5Tget_cset(file_type));
  return memory;
}

// One string held by an attribute (is_attribute) or a dataset: scalar or {1}, fixed-length or
// variable-length.
Status read_one_string(Reader& r, hid_t object, bool is_attribute, const char* what,
                       std::string* value) {
  Id type(is_attribute ? H5Aget_type(object) : H5Dget_type(object), H5Tclose);
  Id space(is_attribute ? H5Aget_space(object) : H5Dget_space(object), H5Sclose);
  if (!type.valid() || !space.valid()) {
    const std::string detail = hdf5_error();
    return r.diag.fail(Status::kMalformed, "%s: %s cannot be inspected (HDF5: %s)", r.name, what,
                       detail.c_str());
  }
  if (H5Tget_class(type.get()) != H5T_STRING) {
    return r.diag.fail(Status::kMalformed, "%s: %s is of %s type, expected a string", r.name, what,
                       class_name(H5Tget_class(type.get())));
  }
  Shape shape;
  SSM_TRY(space_shape(r, space.get(), what, 1, &shape));
  if (shape.elements != 1) {
    return r.diag.fail(Status::kMalformed, "%s: %s holds %s strings, expected one", r.name, what,
                       shape_text(shape).c_str());
  }
  herr_t read_status = 0;
  if (H5Tis_variable_str(type.get()) > 0) {
    Id memory(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(memory.get(), H5T_VARIABLE);
    H5Tset_cset(memory.get(), H5Tget_cset(type.get()));
    char* text = nullptr;
    read_status = is_attribute
                      ? H5Aread(object, memory.get(), &text)
                      : H5Dread(object, memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &text);
    if (read_status >= 0) {
      const size_t length = text == nullptr ? 0 : std::strlen(text);
      if (length > kMaxStringBytes) {
        H5free_memory(text);
        return r.diag.fail(Status::kMalformed, "%s: %s is a string of %zu bytes: absurd", r.name,
                           what, length);
      }
      value->assign(text == nullptr ? "" : text, length);
      H5free_memory(text);
    }
  } else {
    const size_t size = H5Tget_size(type.get());
    if (size == 0 || size > kMaxStringBytes) {
      return r.diag.fail(Status::kMalformed, "%s: %s is a string of %zu bytes: absurd", r.name,
                         what, size);
    }
    Id memory = fixed_string_type(type.get(), size + 1);
    std::string buffer(size + 1, '\0');
    read_status = is_attribute
                      ? H5Aread(object, memory.get(), buffer.data())
                      : H5Dread(object, memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data());
    value->assign(buffer.c_str());
  }
  if (read_status < 0) {
    const std::string detail = hdf5_error();
    return r.diag.fail(Status::kMalformed, "%s: %s cannot be read (HDF5: %s)", r.name, what,
                       detail.c_str());
  }
  return Status::kOk;
}

Status read_string_attribute(Reader& r, hid_t group, const char* group_path, const char* name,
                             std::string* value) {
  const std::string what = std::string(group_path) + " attribute '" + name + "'";
  if (H5Aexists(group, name) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    return r.diag.fail(Status::kMalformed, "%s: %s is missing", r.name, what.c_str());
  }
  Id attribute(H5Aopen(group, name, H5P_DEFAULT), H5Aclose);
  if (!attribute.valid()) {
    const std::string detail = hdf5_error();
    return r.diag.fail(Status::kMalformed, "%s: %s cannot be opened (HDF5: %s)", r.name,
                       what.c_str(), detail.c_str());
  }
  return read_one_string(r, attribute.get(), true, what.c_str(), value);
}

Status read_string_dataset(Reader& r, const char* path, std::string* value) {
  Dataset dataset;
  SSM_TRY(open_dataset(r, path, H5T_STRING, 1, &dataset));
  return read_one_string(r, dataset.id.get(), false, path, value);
}

// A {n} list of fixed-length strings (what the writer below makes), n <= max_count.
Status read_string_list(Reader& r, const char* path, uint64_t max_count,
                        std::vector<std::string>* values) {
  Dataset dataset;
  SSM_TRY(open_dataset(r, path, H5T_STRING, 1, &dataset));
  if (dataset.shape.rank != 1 || dataset.shape.elements > max_count) {
    return r.diag.fail(Status::kMalformed, "%s: %s is %s, expected a list of at most %llu", r.name,
                       path, shape_text(dataset.shape).c_str(),
                       static_cast<unsigned long long>(max_count));
  }
  if (H5Tis_variable_str(dataset.type.get()) > 0) {
    return r.diag.fail(Status::kMalformed,
                       "%s: %s holds variable-length strings, expected fixed-length ones", r.name,
                       path);
  }
  const size_t size = H5Tget_size(dataset.type.get()) + 1;
  const uint64_t count = dataset.shape.elements;
  if (count * size > kMaxStringListBytes) {
    return r.diag.fail(Status::kMalformed, "%s: %s holds %llu strings of %zu bytes: absurd", r.name,
                       path, static_cast<unsigned long long>(count), size - 1);
  }
  Id memory = fixed_string_type(dataset.type.get(), size);
  std::string buffer(static_cast<size_t>(count) * size, '\0');
  SSM_TRY(read_all(r, dataset, path, memory.get(), buffer.data()));
  values->clear();
  for (uint64_t i = 0; i < count; ++i) {
    values->emplace_back(buffer.c_str() + i * size);
  }
  return Status::kOk;
}

// A list of unsigned 32-bit values of exactly `count` entries.
Status read_u32_list(Reader& r, const char* path, uint64_t count, std::vector<uint32_t>* values) {
  std::vector<int64_t> raw;
  Shape shape;
  SSM_TRY(read_integers(r, path, 1, &raw, &shape));
  if (shape.elements != count) {
    return r.diag.fail(Status::kMalformed, "%s: %s has %llu entries, expected %llu", r.name, path,
                       static_cast<unsigned long long>(shape.elements),
                       static_cast<unsigned long long>(count));
  }
  values->resize(raw.size());
  for (size_t i = 0; i < raw.size(); ++i) {
    if (raw[i] < 0 || raw[i] > int64_t{UINT32_MAX}) {
      return r.diag.fail(Status::kMalformed, "%s: %s[%zu] = %lld is out of range", r.name, path, i,
                         static_cast<long long>(raw[i]));
    }
    (*values)[i] = static_cast<uint32_t>(raw[i]);
  }
  return Status::kOk;
}

bool is_group(hid_t file, const char* path) {
  if (!exists(file, path)) {
    return false;
  }
  Id object(H5Oopen(file, path, H5P_DEFAULT), H5Oclose);
  const bool group = object.valid() && H5Iget_type(object.get()) == H5I_GROUP;
  H5Eclear2(H5E_DEFAULT);
  return group;
}

Id open_group(Reader& r, const char* path, Status* status) {
  *status = Status::kOk;
  *status = require_link(r, path, "group ");
  if (!ok(*status)) {
    return Id();
  }
  Id group(H5Gopen2(r.file, path, H5P_DEFAULT), H5Gclose);
  if (!group.valid()) {
    const std::string detail = hdf5_error();
    *status = r.diag.fail(Status::kMalformed,
                          "%s: group %s cannot be opened (HDF5: %s; the file is damaged or "
                          "truncated)",
                          r.name, path, detail.c_str());
  }
  return group;
}

// The /ssmkit group: what the .ssm file holds beyond Statismo's model.
Status read_ssmkit_group(Reader& r, ModelContents* contents) {
  Status status = Status::kOk;
  Id group = open_group(r, "/ssmkit", &status);
  SSM_TRY(status);
  int32_t format_version = 0;
  if (H5Aexists(group.get(), "formatVersion") <= 0) {
    H5Eclear2(H5E_DEFAULT);
    return r.diag.fail(Status::kMalformed, "%s: /ssmkit attribute 'formatVersion' is missing",
                       r.name);
  }
  {
    Id attribute(H5Aopen(group.get(), "formatVersion", H5P_DEFAULT), H5Aclose);
    Id type(attribute.valid() ? H5Aget_type(attribute.get()) : -1, H5Tclose);
    Id space(attribute.valid() ? H5Aget_space(attribute.get()) : -1, H5Sclose);
    if (!type.valid() || H5Tget_class(type.get()) != H5T_INTEGER || !space.valid() ||
        H5Sget_simple_extent_npoints(space.get()) != 1 ||
        H5Aread(attribute.get(), H5T_NATIVE_INT32, &format_version) < 0) {
      H5Eclear2(H5E_DEFAULT);
      return r.diag.fail(Status::kMalformed,
                         "%s: /ssmkit attribute 'formatVersion' is not one integer", r.name);
    }
  }
  if (format_version != 1) {
    return r.diag.fail(Status::kVersionMismatch,
                       "%s: /ssmkit formatVersion is %d; this ssmkit reads version 1", r.name,
                       format_version);
  }
  SSM_TRY(read_single_double(r, "/ssmkit/totalVariance", &contents->total_variance));
  int64_t training = 0;
  SSM_TRY(read_single_integer(r, "/ssmkit/trainingShapeCount", &training));
  if (training < 0 || training > int64_t{model::kMaxModelTrainingShapes}) {
    return r.diag.fail(Status::kMalformed, "%s: /ssmkit/trainingShapeCount %lld is out of range",
                       r.name, static_cast<long long>(training));
  }
  contents->training_shape_count = static_cast<uint32_t>(training);

  if (exists(r.file, "/ssmkit/landmarks")) {
    std::vector<std::string> names;
    SSM_TRY(read_string_list(r, "/ssmkit/landmarks/names", model::kMaxModelLandmarks, &names));
    std::vector<uint32_t> kinds;
    std::vector<uint32_t> elements;
    SSM_TRY(read_u32_list(r, "/ssmkit/landmarks/kinds", names.size(), &kinds));
    SSM_TRY(read_u32_list(r, "/ssmkit/landmarks/elements", names.size(), &elements));
    std::vector<float> barycentric;
    Shape shape;
    SSM_TRY(read_floats(r, "/ssmkit/landmarks/barycentric", 2, &barycentric, &shape));
    if (shape.dims[0] != names.size() || shape.dims[1] != 3) {
      return r.diag.fail(Status::kMalformed,
                         "%s: /ssmkit/landmarks/barycentric is %s, expected {%zu, 3}", r.name,
                         shape_text(shape).c_str(), names.size());
    }
    for (size_t i = 0; i < names.size(); ++i) {
      if (kinds[i] > 1) {
        return r.diag.fail(Status::kMalformed,
                           "%s: /ssmkit/landmarks/kinds[%zu] = %u (0 vertex, 1 surface point)",
                           r.name, i, kinds[i]);
      }
      model::Landmark landmark;
      landmark.name = names[i];
      landmark.kind = static_cast<model::LandmarkKind>(kinds[i]);
      landmark.element = elements[i];
      std::copy_n(barycentric.data() + 3 * i, 3, landmark.barycentric);
      contents->landmarks.push_back(std::move(landmark));
    }
  }
  if (exists(r.file, "/ssmkit/regions")) {
    std::vector<std::string> names;
    SSM_TRY(read_string_list(r, "/ssmkit/regions/names", model::kMaxModelRegions, &names));
    std::vector<uint32_t> counts;
    SSM_TRY(read_u32_list(r, "/ssmkit/regions/counts", names.size(), &counts));
    uint64_t total = 0;
    for (uint32_t count : counts) {
      total += count;
    }
    std::vector<uint32_t> vertices;
    SSM_TRY(read_u32_list(r, "/ssmkit/regions/vertices", total, &vertices));
    size_t first = 0;
    for (size_t i = 0; i < names.size(); ++i) {
      model::Region region;
      region.name = names[i];
      region.vertices.assign(vertices.begin() + static_cast<ptrdiff_t>(first),
                             vertices.begin() + static_cast<ptrdiff_t>(first + counts[i]));
      first += counts[i];
      contents->regions.push_back(std::move(region));
    }
  }
  if (exists(r.file, "/ssmkit/metadata")) {
    std::vector<std::string> keys;
    std::vector<std::string> values;
    SSM_TRY(read_string_list(r, "/ssmkit/metadata/keys", model::kMaxModelMetadata, &keys));
    SSM_TRY(read_string_list(r, "/ssmkit/metadata/values", model::kMaxModelMetadata, &values));
    if (keys.size() != values.size()) {
      return r.diag.fail(Status::kMalformed, "%s: /ssmkit/metadata has %zu keys but %zu values",
                         r.name, keys.size(), values.size());
    }
    for (size_t i = 0; i < keys.size(); ++i) {
      contents->metadata.emplace_back(std::move(keys[i]), std::move(values[i]));
    }
  }
  return Status::kOk;
}

// ssmkit's modes are orthonormal. Statismo's PCA models are; Scalismo's low-rank Gaussian-process
// models are not (their columns are Nystrom eigenfunctions sampled at the points: in Scalismo's
// asm-model.h5 the squared column norms are 1256..1471 and columns overlap). Such a basis B with
// variances L describes shapes mean + B b, b ~ N(0, L), i.e. covariance B L B^T; the same
// distribution in orthonormal form: C = B L^1/2, C^T C = V S^2 V^T, modes U = C V S^-1 and
// variances S^2 (descending). An orthonormal basis is kept as stored, bit for bit.
// `written_by_ssmkit` (the /ssmkit group is present): ssmkit writes orthonormal modes, so a basis
// that is not is damage and refused rather than re-expressed.
Status orthonormalize_if_needed(Reader& r, ModelContents* contents, bool written_by_ssmkit,
                                bool* changed) {
  *changed = false;
  const Eigen::Index dimension = static_cast<Eigen::Index>(contents->mean.size());
  const Eigen::Index k = static_cast<Eigen::Index>(contents->variances.size());
  const Eigen::MatrixXd basis =
      Eigen::Map<const Eigen::MatrixXf>(contents->modes.data(), dimension, k).cast<double>();
  const Eigen::MatrixXd gram = basis.transpose() * basis;
  const double deviation = (gram - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff();
  if (deviation <= model::kModeOrthonormalityTolerance) {
    return Status::kOk;
  }
  if (written_by_ssmkit) {
    return r.diag.fail(Status::kMalformed,
                       "%s: /model/pcaBasis is not orthonormal (max |B^T B - I| = %g) although "
                       "the file has an /ssmkit group (ssmkit writes orthonormal modes): damaged",
                       r.name, deviation);
  }
  Eigen::VectorXd scale(k);
  for (Eigen::Index j = 0; j < k; ++j) {
    scale(j) = std::sqrt(double{contents->variances[static_cast<size_t>(j)]});
  }
  const Eigen::MatrixXd small = scale.asDiagonal() * gram * scale.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(small);
  if (solver.info() != Eigen::Success) {
    return r.diag.fail(Status::kMalformed,
                       "%s: /model/pcaBasis is not orthonormal (max |B^T B - I| = %g) and its "
                       "covariance could not be decomposed",
                       r.name, deviation);
  }
  const Eigen::VectorXd eigenvalues = solver.eigenvalues();  // ascending
  if (!(eigenvalues(0) > 1e-12 * eigenvalues(k - 1))) {
    return r.diag.fail(Status::kMalformed,
                       "%s: /model/pcaBasis is not orthonormal (max |B^T B - I| = %g) and its "
                       "columns are linearly dependent (covariance eigenvalues %g .. %g)",
                       r.name, deviation, eigenvalues(0), eigenvalues(k - 1));
  }
  const Eigen::MatrixXd modes = basis * scale.asDiagonal() * solver.eigenvectors() *
                                eigenvalues.cwiseSqrt().cwiseInverse().asDiagonal();
  for (Eigen::Index j = 0; j < k; ++j) {
    const Eigen::Index from = k - 1 - j;  // descending variance
    contents->variances[static_cast<size_t>(j)] = static_cast<float>(eigenvalues(from));
    for (Eigen::Index i = 0; i < dimension; ++i) {
      contents->modes[static_cast<size_t>(j * dimension + i)] = static_cast<float>(modes(i, from));
    }
  }
  *changed = true;
  return Status::kOk;
}

herr_t collect_link(hid_t, const char* name, const H5L_info_t*, void* data) {
  static_cast<std::vector<std::string>*>(data)->emplace_back(name);
  return 0;
}

Status read_model(Reader& r, ModelContents* contents) {
  // Version: Scalismo's readStandardPCAbasis requires /version for the standard representers.
  int64_t major = 0;
  int64_t minor = 0;
  SSM_TRY(read_single_integer(r, "/version/majorVersion", &major));
  SSM_TRY(read_single_integer(r, "/version/minorVersion", &minor));
  const bool scaled_basis = major == 0 && minor == 8;
  if (!(scaled_basis || (major == 0 && minor == 9) || major == 1)) {
    return r.diag.fail(Status::kVersionMismatch,
                       "%s: Statismo version %lld.%lld; ssmkit reads 0.8, 0.9 and 1.x", r.name,
                       static_cast<long long>(major), static_cast<long long>(minor));
  }

  // Representer.
  Status status = Status::kOk;
  Id representer = open_group(r, "/representer", &status);
  SSM_TRY(status);
  std::string representer_name;
  SSM_TRY(read_string_attribute(r, representer.get(), "/representer", "name", &representer_name));
  if (representer_name == "vtkPolyDataRepresenter" || representer_name == "itkMeshRepresenter") {
    return r.diag.fail(Status::kUnsupported,
                       "%s: representer '%s' stores its reference as an embedded VTK file, which "
                       "ssmkit does not read (convert the model with a newer Statismo first)",
                       r.name, representer_name.c_str());
  }
  std::string dataset_type;
  SSM_TRY(
      read_string_attribute(r, representer.get(), "/representer", "datasetType", &dataset_type));
  const bool polygon_mesh = dataset_type == "POLYGON_MESH";
  if (!polygon_mesh && dataset_type != "POINT_SET") {
    return r.diag.fail(Status::kUnsupported,
                       "%s: representer '%s' has datasetType '%s'; ssmkit reads triangle meshes "
                       "(POLYGON_MESH) and point sets (POINT_SET) only",
                       r.name, representer_name.c_str(), dataset_type.c_str());
  }

  std::vector<float> points;
  Shape points_shape;
  SSM_TRY(read_floats(r, "/representer/points", 2, &points, &points_shape));
  if (points_shape.dims[0] != 3 || points_shape.dims[1] < 1 ||
      points_shape.dims[1] > model::kMaxModelPoints) {
    return r.diag.fail(Status::kMalformed,
                       "%s: /representer/points is %s, expected {3, N} with 1 <= N <= %u", r.name,
                       shape_text(points_shape).c_str(), model::kMaxModelPoints);
  }
  const uint64_t point_count = points_shape.dims[1];
  const uint64_t dimension = 3 * point_count;

  // Model.
  Shape shape;
  SSM_TRY(read_floats(r, "/model/mean", 1, &contents->mean, &shape));
  if (shape.dims[0] != dimension) {
    return r.diag.fail(Status::kMalformed,
                       "%s: /model/mean has %llu values, expected 3N = %llu for the N = %llu "
                       "representer points",
                       r.name, static_cast<unsigned long long>(shape.dims[0]),
                       static_cast<unsigned long long>(dimension),
                       static_cast<unsigned long long>(point_count));
  }
  SSM_TRY(read_floats(r, "/model/pcaVariance", 1, &contents->variances, &shape));
  const uint64_t mode_count = shape.dims[0];
  if (mode_count < 1 || mode_count > model::kMaxModelModes) {
    return r.diag.fail(Status::kMalformed, "%s: /model/pcaVariance has %llu modes, expected 1..%u",
                       r.name, static_cast<unsigned long long>(mode_count), model::kMaxModelModes);
  }
  for (size_t k = 0; k < contents->variances.size(); ++k) {
    const float variance = contents->variances[k];
    if (variance <= 0) {
      return r.diag.fail(Status::kMalformed,
                         "%s: /model/pcaVariance[%zu] = %g; ssmkit needs positive variances",
                         r.name, k, static_cast<double>(variance));
    }
    if (k > 0 && variance > contents->variances[k - 1]) {
      return r.diag.fail(
          Status::kMalformed, "%s: /model/pcaVariance increases at mode %zu (%g after %g)", r.name,
          k, static_cast<double>(variance), static_cast<double>(contents->variances[k - 1]));
    }
  }
  // The basis is the largest array: its declared shape is checked before it is read.
  {
    Dataset basis_set;
    SSM_TRY(open_dataset(r, "/model/pcaBasis", H5T_FLOAT, 2, &basis_set));
    const Shape& basis_shape = basis_set.shape;
    if (basis_shape.rank != 2 || basis_shape.dims[0] != dimension ||
        basis_shape.dims[1] != mode_count) {
      return r.diag.fail(Status::kMalformed,
                         "%s: /model/pcaBasis is %s, expected {3N, k} = {%llu, %llu} (k from "
                         "/model/pcaVariance)",
                         r.name, shape_text(basis_shape).c_str(),
                         static_cast<unsigned long long>(dimension),
                         static_cast<unsigned long long>(mode_count));
    }
  }
  std::vector<float> basis;
  SSM_TRY(read_floats(r, "/model/pcaBasis", 2, &basis, &shape));
  double noise_variance = 0;
  SSM_TRY(read_single_double(r, "/model/noiseVariance", &noise_variance));
  if (noise_variance < 0) {
    return r.diag.fail(Status::kMalformed, "%s: /model/noiseVariance = %g is negative", r.name,
                       noise_variance);
  }

  // Row-major {3N, k} -> mode-major; 0.8 stored U * sqrt(lambda) (StatismoIO.h divides it out).
  contents->point_count = static_cast<uint32_t>(point_count);
  contents->modes.resize(static_cast<size_t>(dimension * mode_count));
  for (uint64_t k = 0; k < mode_count; ++k) {
    const double scale = scaled_basis ? 1.0 / std::sqrt(double{contents->variances[k]}) : 1.0;
    for (uint64_t i = 0; i < dimension; ++i) {
      const float value = basis[i * mode_count + k];
      contents->modes[k * dimension + i] =
          scaled_basis ? static_cast<float>(double{value} * scale) : value;
    }
  }

  const bool written_by_ssmkit = is_group(r.file, "/ssmkit");
  bool orthonormalized = false;
  SSM_TRY(orthonormalize_if_needed(r, contents, written_by_ssmkit, &orthonormalized));

  if (polygon_mesh) {
    std::vector<int64_t> cells;
    Shape cells_shape;
    SSM_TRY(read_integers(r, "/representer/cells", 2, &cells, &cells_shape));
    if (cells_shape.dims[0] != 3 || cells_shape.dims[1] < 1 ||
        cells_shape.dims[1] > model::kMaxModelTriangles) {
      return r.diag.fail(Status::kMalformed,
                         "%s: /representer/cells is %s, expected {3, M} triangles (1 <= M <= %u)",
                         r.name, shape_text(cells_shape).c_str(), model::kMaxModelTriangles);
    }
    const uint64_t triangle_count = cells_shape.dims[1];
    contents->triangles.resize(static_cast<size_t>(3 * triangle_count));
    for (uint64_t t = 0; t < triangle_count; ++t) {
      for (uint64_t c = 0; c < 3; ++c) {
        const int64_t id = cells[c * triangle_count + t];
        if (id < 0 || static_cast<uint64_t>(id) >= point_count) {
          return r.diag.fail(Status::kMalformed,
                             "%s: /representer/cells: triangle %llu corner %llu is point %lld, "
                             "outside 0..%llu",
                             r.name, static_cast<unsigned long long>(t),
                             static_cast<unsigned long long>(c), static_cast<long long>(id),
                             static_cast<unsigned long long>(point_count - 1));
        }
        contents->triangles[3 * t + c] = static_cast<uint32_t>(id);
      }
    }
  }

  if (written_by_ssmkit) {
    return read_ssmkit_group(r, contents);
  }

  // A file from Statismo or Scalismo: what ssmkit cannot know is said in the metadata.
  double total = 0;
  for (float variance : contents->variances) {
    total += variance;
  }
  contents->total_variance = total;
  contents->training_shape_count = 0;
  char version[64];
  std::snprintf(version, sizeof(version), "statismo %lld.%lld", static_cast<long long>(major),
                static_cast<long long>(minor));
  contents->metadata.emplace_back("source_format", version);
  contents->metadata.emplace_back("statismo_representer", representer_name);
  if (orthonormalized) {
    contents->metadata.emplace_back(
        "statismo_basis",
        "not orthonormal in the file: re-expressed as orthonormal modes with the same covariance");
  }
  std::string build_time;
  if (exists(r.file, "/modelinfo/build-time") &&
      ok(read_string_dataset(r, "/modelinfo/build-time", &build_time))) {
    contents->metadata.emplace_back("statismo_build_time", build_time);
  }
  r.diag.clear();  // model info is informative only: an unreadable build time is left out
  char noise[64];
  std::snprintf(noise, sizeof(noise), "%.9g", noise_variance);
  contents->metadata.emplace_back("statismo_noise_variance", noise);
  std::vector<std::string> links;
  hsize_t index = 0;
  H5Literate(r.file, H5_INDEX_NAME, H5_ITER_INC, &index, collect_link, &links);
  H5Eclear2(H5E_DEFAULT);
  std::string ignored;
  for (const std::string& link : links) {
    if (link != "version" && link != "representer" && link != "model" && link != "modelinfo") {
      ignored += (ignored.empty() ? "/" : " /") + link;
    }
  }
  if (!ignored.empty()) {
    contents->metadata.emplace_back("statismo_ignored", ignored);
  }
  return Status::kOk;
}

bool has_hdf5_signature(std::string_view bytes) {
  static constexpr char kSignature[8] = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  // The superblock sits at 0 or after a user block of 512 * 2^k bytes.
  for (uint64_t at = 0; at + 8 <= bytes.size(); at = at == 0 ? 512 : at * 2) {
    if (std::memcmp(bytes.data() + at, kSignature, 8) == 0) {
      return true;
    }
  }
  return false;
}

// ---- Writing -----------------------------------------------------------------------------------

struct Writer {
  Diagnostics& diag;

  Status fail(const char* what) {
    const std::string detail = hdf5_error();
    return diag.fail(Status::kIo, "writing the Statismo image: %s failed (HDF5: %s)", what,
                     detail.c_str());
  }

  Status group(hid_t parent, const char* name, Id* out) {
    *out = Id(H5Gcreate2(parent, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    return out->valid() ? Status::kOk : fail(name);
  }

  Status dataset(hid_t parent, const char* name, hid_t file_type, hid_t memory_type, int rank,
                 const hsize_t* dims, const void* data) {
    Id space(rank == 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple(rank, dims, nullptr), H5Sclose);
    if (!space.valid()) {
      return fail(name);
    }
    Id set(H5Dcreate2(parent, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
           H5Dclose);
    if (!set.valid() || H5Dwrite(set.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
      return fail(name);
    }
    return Status::kOk;
  }

  Status floats(hid_t parent, const char* name, int rank, const hsize_t* dims, const float* data) {
    return dataset(parent, name, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, rank, dims, data);
  }

  // A fixed-length NUL-terminated string type of `size` bytes (as Scalismo writes strings).
  static Id string_type(size_t size, H5T_cset_t cset) {
    Id type(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(type.get(), size);
    H5Tset_strpad(type.get(), H5T_STR_NULLTERM);
    H5Tset_cset(type.get(), cset);
    return type;
  }

  Status string_attribute(hid_t object, const char* name, const std::string& value) {
    Id type = string_type(value.size() + 1, H5T_CSET_ASCII);
    const hsize_t one = 1;
    Id space(H5Screate_simple(1, &one, nullptr), H5Sclose);
    Id attribute(H5Acreate2(object, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                 H5Aclose);
    if (!attribute.valid() || H5Awrite(attribute.get(), type.get(), value.c_str()) < 0) {
      return fail(name);
    }
    return Status::kOk;
  }

  Status string_list(hid_t parent, const char* name, const std::vector<std::string>& values) {
    size_t size = 1;
    for (const std::string& value : values) {
      size = std::max(size, value.size() + 1);
    }
    std::string buffer(values.size() * size, '\0');
    for (size_t i = 0; i < values.size(); ++i) {
      std::memcpy(buffer.data() + i * size, values[i].data(), values[i].size());
    }
    Id type = string_type(size, H5T_CSET_UTF8);
    const hsize_t count = values.size();
    return dataset(parent, name, type.get(), type.get(), 1, &count, buffer.data());
  }

  Status u32_list(hid_t parent, const char* name, const std::vector<uint32_t>& values) {
    const hsize_t count = values.size();
    return dataset(parent, name, H5T_STD_U32LE, H5T_NATIVE_UINT32, 1, &count, values.data());
  }
};

bool hdf5_name_safe(const std::string& key) {
  return !key.empty() && key != "." && std::all_of(key.begin(), key.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-';
  });
}

Status write_image(const ModelContents& c, hid_t file, Diagnostics& diag) {
  Writer w{diag};
  const hsize_t n = c.point_count;
  const hsize_t dimension = 3 * n;
  const hsize_t k = c.mode_count();
  const hsize_t t = c.triangles.size() / 3;

  Id version;
  SSM_TRY(w.group(file, "version", &version));
  const int32_t major = 0;
  const int32_t minor = 9;
  SSM_TRY(w.dataset(version.get(), "majorVersion", H5T_STD_I32LE, H5T_NATIVE_INT32, 0, nullptr,
                    &major));
  SSM_TRY(w.dataset(version.get(), "minorVersion", H5T_STD_I32LE, H5T_NATIVE_INT32, 0, nullptr,
                    &minor));

  Id representer;
  SSM_TRY(w.group(file, "representer", &representer));
  SSM_TRY(w.string_attribute(representer.get(), "name", kRepresenterName));
  SSM_TRY(w.string_attribute(representer.get(), "version/majorVersion", "0"));
  SSM_TRY(w.string_attribute(representer.get(), "version/minorVersion", "9"));
  SSM_TRY(
      w.string_attribute(representer.get(), "datasetType", t > 0 ? "POLYGON_MESH" : "POINT_SET"));
  // ssmkit keeps no separate reference: the reference is the mean, as Scalismo's mean
  // deformation is then zero and its instances are mean + P b, the same as ssmkit's.
  std::vector<float> points(static_cast<size_t>(dimension));
  for (hsize_t j = 0; j < n; ++j) {
    for (hsize_t d = 0; d < 3; ++d) {
      points[d * n + j] = c.mean[3 * j + d];
    }
  }
  const hsize_t points_dims[2] = {3, n};
  SSM_TRY(w.floats(representer.get(), "points", 2, points_dims, points.data()));
  if (t > 0) {
    std::vector<int32_t> cells(static_cast<size_t>(3 * t));
    for (hsize_t i = 0; i < t; ++i) {
      for (hsize_t d = 0; d < 3; ++d) {
        cells[d * t + i] = static_cast<int32_t>(c.triangles[3 * i + d]);
      }
    }
    const hsize_t cells_dims[2] = {3, t};
    SSM_TRY(w.dataset(representer.get(), "cells", H5T_STD_I32LE, H5T_NATIVE_INT32, 2, cells_dims,
                      cells.data()));
  }

  Id model_group;
  SSM_TRY(w.group(file, "model", &model_group));
  SSM_TRY(w.floats(model_group.get(), "mean", 1, &dimension, c.mean.data()));
  const float noise = 0;
  const hsize_t one = 1;
  SSM_TRY(w.floats(model_group.get(), "noiseVariance", 1, &one, &noise));
  std::vector<float> basis(static_cast<size_t>(dimension * k));
  for (hsize_t mode = 0; mode < k; ++mode) {
    for (hsize_t i = 0; i < dimension; ++i) {
      basis[i * k + mode] = c.modes[mode * dimension + i];
    }
  }
  const hsize_t basis_dims[2] = {dimension, k};
  SSM_TRY(w.floats(model_group.get(), "pcaBasis", 2, basis_dims, basis.data()));
  SSM_TRY(w.floats(model_group.get(), "pcaVariance", 1, &k, c.variances.data()));

  // Statismo's ModelInfo: build time, one builder with its parameters.
  std::string date;
  std::string builder = "ssmkit";
  for (const auto& [key, value] : c.metadata) {
    if (key == "date") date = value;
    if (key == "builder") builder = value;
  }
  Id info;
  SSM_TRY(w.group(file, "modelinfo", &info));
  SSM_TRY(w.string_list(info.get(), "build-time", {date}));
  Id builder_group;
  SSM_TRY(w.group(info.get(), "modelBuilder-0", &builder_group));
  SSM_TRY(w.string_list(builder_group.get(), "buildTime", {date}));
  SSM_TRY(w.string_list(builder_group.get(), "builderName", {builder}));
  Id parameters;
  SSM_TRY(w.group(builder_group.get(), "parameters", &parameters));
  for (const auto& [key, value] : c.metadata) {
    if (hdf5_name_safe(key)) {
      SSM_TRY(w.string_list(parameters.get(), key.c_str(), {value}));
    }
  }
  Id data_info;
  SSM_TRY(w.group(builder_group.get(), "dataInfo", &data_info));

  // /ssmkit: everything else of the .ssm file.
  Id extra;
  SSM_TRY(w.group(file, "ssmkit", &extra));
  {
    const int32_t format_version = 1;
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id attribute(H5Acreate2(extra.get(), "formatVersion", H5T_STD_I32LE, space.get(), H5P_DEFAULT,
                            H5P_DEFAULT),
                 H5Aclose);
    if (!attribute.valid() || H5Awrite(attribute.get(), H5T_NATIVE_INT32, &format_version) < 0) {
      return w.fail("formatVersion");
    }
  }
  SSM_TRY(w.dataset(extra.get(), "totalVariance", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 0, nullptr,
                    &c.total_variance));
  SSM_TRY(w.dataset(extra.get(), "trainingShapeCount", H5T_STD_U32LE, H5T_NATIVE_UINT32, 0, nullptr,
                    &c.training_shape_count));
  if (!c.landmarks.empty()) {
    Id group;
    SSM_TRY(w.group(extra.get(), "landmarks", &group));
    std::vector<std::string> names;
    std::vector<uint32_t> kinds;
    std::vector<uint32_t> elements;
    std::vector<float> barycentric;
    for (const model::Landmark& landmark : c.landmarks) {
      names.push_back(landmark.name);
      kinds.push_back(static_cast<uint32_t>(landmark.kind));
      elements.push_back(landmark.element);
      barycentric.insert(barycentric.end(), landmark.barycentric, landmark.barycentric + 3);
    }
    SSM_TRY(w.string_list(group.get(), "names", names));
    SSM_TRY(w.u32_list(group.get(), "kinds", kinds));
    SSM_TRY(w.u32_list(group.get(), "elements", elements));
    const hsize_t dims[2] = {names.size(), 3};
    SSM_TRY(w.floats(group.get(), "barycentric", 2, dims, barycentric.data()));
  }
  if (!c.regions.empty()) {
    Id group;
    SSM_TRY(w.group(extra.get(), "regions", &group));
    std::vector<std::string> names;
    std::vector<uint32_t> counts;
    std::vector<uint32_t> vertices;
    for (const model::Region& region : c.regions) {
      names.push_back(region.name);
      counts.push_back(static_cast<uint32_t>(region.vertices.size()));
      vertices.insert(vertices.end(), region.vertices.begin(), region.vertices.end());
    }
    SSM_TRY(w.string_list(group.get(), "names", names));
    SSM_TRY(w.u32_list(group.get(), "counts", counts));
    SSM_TRY(w.u32_list(group.get(), "vertices", vertices));
  }
  if (!c.metadata.empty()) {
    Id group;
    SSM_TRY(w.group(extra.get(), "metadata", &group));
    std::vector<std::string> keys;
    std::vector<std::string> values;
    for (const auto& [key, value] : c.metadata) {
      keys.push_back(key);
      values.push_back(value);
    }
    SSM_TRY(w.string_list(group.get(), "keys", keys));
    SSM_TRY(w.string_list(group.get(), "values", values));
  }
  return Status::kOk;
}

}  // namespace

Status read_statismo_bytes(std::string_view bytes, const char* name, ModelContents* contents,
                           Diagnostics& diag) {
  if (contents == nullptr || name == nullptr) {
    return diag.fail(Status::kNullArgument, "read_statismo_bytes: contents or name is NULL");
  }
  *contents = ModelContents{};
  if (!has_hdf5_signature(bytes)) {
    return diag.fail(Status::kMalformed,
                     "%s: not an HDF5 file (no HDF5 signature; %zu bytes), so not a Statismo "
                     "model",
                     name, bytes.size());
  }
  std::lock_guard<std::mutex> lock(hdf5_mutex());
  silence_hdf5();
  // HDF5 opens the bytes in memory (core driver, no backing store): it never touches the file.
  Id access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  if (!access.valid() || H5Pset_fapl_core(access.get(), 1 << 20, 0) < 0 ||
      H5Pset_fclose_degree(access.get(), H5F_CLOSE_STRONG) < 0 ||
      H5Pset_file_image(access.get(), const_cast<char*>(bytes.data()), bytes.size()) < 0) {
    const std::string detail = hdf5_error();
    return diag.fail(Status::kInternal, "%s: cannot set up HDF5 to read it (HDF5: %s)", name,
                     detail.c_str());
  }
  // The core driver refuses an image whose name exists on disk ("file already exists"), so it
  // gets one that cannot: only the messages below name the real file.
  Id file(H5Fopen(kImageName, H5F_ACC_RDONLY, access.get()), H5Fclose);
  if (!file.valid()) {
    const std::string detail = hdf5_error();
    return diag.fail(Status::kMalformed,
                     "%s: HDF5 cannot open it (HDF5: %s; the file is truncated or damaged)", name,
                     detail.c_str());
  }
  Reader reader{file.get(), name, diag};
  const Status status = read_model(reader, contents);
  file.reset();
  H5Eclear2(H5E_DEFAULT);
  if (!ok(status)) {
    *contents = ModelContents{};
    return status;
  }
  // The one validation of models (orthonormal modes, landmarks, regions, ...).
  std::vector<std::byte> image;
  if (const Status valid = model::serialize_model(*contents, &image, diag); !ok(valid)) {
    *contents = ModelContents{};
    return diag.add_context("%s: not a valid shape model: ", name);
  }
  return Status::kOk;
}

Status read_statismo_file(const std::string& path, ModelContents* contents, Diagnostics& diag) {
  std::string bytes;
  SSM_TRY(read_whole_file(path.c_str(), &bytes, diag));
  return read_statismo_bytes(bytes, path.c_str(), contents, diag);
}

Status statismo_bytes(const ModelContents& contents, std::string* bytes, Diagnostics& diag) {
  if (bytes == nullptr) {
    return diag.fail(Status::kNullArgument, "statismo_bytes: bytes is NULL");
  }
  bytes->clear();
  std::vector<std::byte> check;
  SSM_TRY(model::serialize_model(contents, &check, diag));

  std::lock_guard<std::mutex> lock(hdf5_mutex());
  silence_hdf5();
  Id access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  if (!access.valid() || H5Pset_fapl_core(access.get(), 1 << 20, 0) < 0 ||
      H5Pset_fclose_degree(access.get(), H5F_CLOSE_STRONG) < 0) {
    const std::string detail = hdf5_error();
    return diag.fail(Status::kInternal, "cannot set up HDF5 to write (HDF5: %s)", detail.c_str());
  }
  // Without a backing store the core driver keeps the whole file in memory under this name.
  Id file(H5Fcreate(kImageName, H5F_ACC_TRUNC, H5P_DEFAULT, access.get()), H5Fclose);
  if (!file.valid()) {
    const std::string detail = hdf5_error();
    return diag.fail(Status::kIo, "cannot create an HDF5 image in memory (HDF5: %s)",
                     detail.c_str());
  }
  SSM_TRY(write_image(contents, file.get(), diag));
  if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) {
    return Writer{diag}.fail("flush");
  }
  const ssize_t size = H5Fget_file_image(file.get(), nullptr, 0);
  if (size <= 0) {
    return Writer{diag}.fail("taking the file image");
  }
  bytes->resize(static_cast<size_t>(size));
  if (H5Fget_file_image(file.get(), bytes->data(), bytes->size()) != size) {
    bytes->clear();
    return Writer{diag}.fail("copying the file image");
  }
  return Status::kOk;
}

Status write_statismo_file(const std::string& path, const ModelContents& contents,
                           Diagnostics& diag) {
  std::string bytes;
  if (const Status status = statismo_bytes(contents, &bytes, diag); !ok(status)) {
    return diag.add_context("%s: ", path.c_str());
  }
  return write_file_atomically(path.c_str(), bytes, diag);
}

bool has_statismo_extension(std::string_view path) {
  if (path.size() < 3) {
    return false;
  }
  const std::string_view tail = path.substr(path.size() - 3);
  return tail[0] == '.' && (tail[1] == 'h' || tail[1] == 'H') && tail[2] == '5';
}

}  // namespace ssm::statismo
