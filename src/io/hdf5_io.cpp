#include "io/hdf5_io.hpp"

#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <functional>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <type_traits>
#include <vector>

#include "io/atomic_file.hpp"

namespace shoal::io {
namespace {

// ---------------------------------------------------------------------------------------------
// Error handling

/// The innermost few descriptions on HDF5's error stack, e.g. "unable to open file". HDF5
/// clears the stack at the start of every API call, so this must run right after the failure.
std::string hdf5_error_details() {
  struct Collected {
    std::string text;
    int count = 0;
  } collected;
  auto collect = [](unsigned, const H5E_error2_t* error, void* client) -> herr_t {
    auto* out = static_cast<Collected*>(client);
    if (error->desc != nullptr && error->desc[0] != '\0') {
      if (!out->text.empty()) out->text += "; ";
      out->text += error->desc;
    }
    // The innermost entries say what went wrong; the outer ones only repeat the call chain.
    return ++out->count < 3 ? 0 : 1;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, collect, &collected);
  if (collected.text.empty()) return "";
  // Some descriptions embed ctime() output; keep the exception message on one line.
  for (char& c : collected.text) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return " (HDF5: " + collected.text + ")";
}

[[noreturn]] void throw_hdf5_error(const std::string& what) {
  throw std::runtime_error("shoal::io: " + what + hdf5_error_details());
}

[[noreturn]] void throw_format_error(const std::string& what) {
  throw std::runtime_error("shoal::io: " + what);
}

void check_status(herr_t status, const std::string& what) {
  if (status < 0) throw_hdf5_error(what);
}

/// Switches off HDF5's automatic printing of its error stack to stderr for the lifetime of the
/// object: failures become exceptions with the relevant text instead. The previous handler is
/// restored afterwards, so other HDF5 users in the process keep their own settings.
class ScopedHdf5ErrorSilencer {
 public:
  ScopedHdf5ErrorSilencer() {
    restore_ = H5Eget_auto2(H5E_DEFAULT, &previous_function_, &previous_data_) >= 0;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~ScopedHdf5ErrorSilencer() {
    if (restore_) H5Eset_auto2(H5E_DEFAULT, previous_function_, previous_data_);
  }
  ScopedHdf5ErrorSilencer(const ScopedHdf5ErrorSilencer&) = delete;
  ScopedHdf5ErrorSilencer& operator=(const ScopedHdf5ErrorSilencer&) = delete;

 private:
  H5E_auto2_t previous_function_ = nullptr;
  void* previous_data_ = nullptr;
  bool restore_ = false;
};

// ---------------------------------------------------------------------------------------------
// RAII handles

/// Owns one HDF5 identifier and releases it with the matching H5?close function.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);

  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  ~Handle() { release(); }
  Handle(Handle&& other) noexcept
      : id_(std::exchange(other.id_, H5I_INVALID_HID)), closer_(other.closer_) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      release();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
      closer_ = other.closer_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  hid_t get() const { return id_; }

  /// Closes now and reports failure: for files, H5Fclose flushes metadata, so its error matters.
  void close_or_throw(const std::string& what) {
    const herr_t status = closer_(std::exchange(id_, H5I_INVALID_HID));
    check_status(status, what);
  }

 private:
  void release() noexcept {
    if (id_ >= 0 && closer_ != nullptr) closer_(id_);
    id_ = H5I_INVALID_HID;
  }

  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

Handle checked(hid_t id, Handle::Closer closer, const std::string& what) {
  if (id < 0) throw_hdf5_error(what);
  return Handle(id, closer);
}

Handle make_property_list(hid_t property_class, const std::string& path) {
  return checked(H5Pcreate(property_class), H5Pclose,
                 "cannot create an HDF5 property list for '" + path + "'");
}

Handle make_dataspace(const std::vector<hsize_t>& dims, const std::string& what) {
  if (dims.empty()) return checked(H5Screate(H5S_SCALAR), H5Sclose, what);
  return checked(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose,
                 what);
}

/// Variable-length UTF-8 string type: no size limit, and h5py reads it back as `str`.
Handle make_string_type(const std::string& what) {
  Handle type = checked(H5Tcopy(H5T_C_S1), H5Tclose, what);
  check_status(H5Tset_size(type.get(), H5T_VARIABLE), what);
  check_status(H5Tset_cset(type.get(), H5T_CSET_UTF8), what);
  return type;
}

// ---------------------------------------------------------------------------------------------
// Validation shared by particle and grid writers

/// n * m, or throws: an overflow here would make the size checks meaningless.
std::size_t checked_product(std::size_t n, std::size_t m, const std::string& what) {
  if (m != 0 && n > std::numeric_limits<std::size_t>::max() / m) {
    throw_format_error(what + ": element count overflows");
  }
  return n * m;
}

void validate_name(const std::string& name, const std::string& kind, const std::string& path) {
  if (name.empty() || name == "." || name.find('/') != std::string::npos ||
      name.find('\0') != std::string::npos) {
    throw_format_error("invalid " + kind + " name '" + name + "' for '" + path +
                       "' (must be non-empty and contain no '/' or NUL)");
  }
}

template <class Field>
void validate_field(const Field& field, std::size_t items, std::set<std::string>& seen_names,
                    const std::string& path) {
  validate_name(field.name, "field", path);
  if (!seen_names.insert(field.name).second) {
    throw_format_error("duplicate field '" + field.name + "' for '" + path + "'");
  }
  if (field.components < 1) {
    throw_format_error("field '" + field.name + "' for '" + path + "' has " +
                       std::to_string(field.components) + " components (need at least 1)");
  }
  const std::size_t expected = checked_product(items, static_cast<std::size_t>(field.components),
                                               "field '" + field.name + "'");
  if (field.data.size() != expected) {
    throw_format_error("field '" + field.name + "' for '" + path + "' holds " +
                       std::to_string(field.data.size()) + " values, expected " +
                       std::to_string(items) + " x " + std::to_string(field.components) + " = " +
                       std::to_string(expected));
  }
}

void validate_particle_frame(const std::string& path, const ParticleFrame& frame) {
  std::set<std::string> names;
  bool has_position = false;
  for (const RealField& field : frame.reals) {
    validate_field(field, frame.n, names, path);
    if (field.name == "position") {
      if (field.components != 3) {
        throw_format_error("field 'position' for '" + path + "' must have 3 components, has " +
                           std::to_string(field.components));
      }
      has_position = true;
    }
  }
  for (const IntField& field : frame.ints) {
    if (field.name == "position") {
      throw_format_error("field 'position' for '" + path + "' must be a real field");
    }
    validate_field(field, frame.n, names, path);
  }
  if (!has_position) {
    throw_format_error("particle frame for '" + path + "' has no real field 'position'");
  }
  if (frame.contacts.ids.size() % 2 != 0 || frame.contacts.spring.size() != 3 * frame.contacts.size()) {
    throw_format_error("contact table for '" + path + "' must hold 2 ids and 3 spring components per contact");
  }
  for (const auto& [key, value] : frame.attributes) {
    validate_name(key, "attribute", path);
    if (key == "time" || key == "step") {
      throw_format_error("attribute name '" + key + "' for '" + path + "' is reserved");
    }
    if (value.find('\0') != std::string::npos) {
      throw_format_error("attribute '" + key + "' for '" + path + "' contains a NUL byte");
    }
  }
}

std::size_t cell_count(const std::array<int, 3>& cells, const std::string& path) {
  std::size_t count = 1;
  for (int axis = 0; axis < 3; ++axis) {
    if (cells[axis] < 1) {
      throw_format_error("grid for '" + path + "' has " + std::to_string(cells[axis]) +
                         " cells along axis " + std::to_string(axis) + " (need at least 1)");
    }
    count =
        checked_product(count, static_cast<std::size_t>(cells[axis]), "grid for '" + path + "'");
  }
  return count;
}

void validate_grid_frame(const std::string& path, const GridFrame& grid) {
  const std::size_t cells = cell_count(grid.cells, path);
  std::set<std::string> names;
  for (const RealField& field : grid.cell_fields) validate_field(field, cells, names, path);
}

// ---------------------------------------------------------------------------------------------
// Writing

/// Shared context of one file being written: the open file plus the names for messages.
struct Writer {
  hid_t file;
  hid_t dataset_creation;  // object timestamps off, so identical frames give identical bytes
  const std::string& path;
};

void write_dataset(const Writer& writer, const std::string& name, hid_t file_type,
                   hid_t memory_type, const std::vector<hsize_t>& dims, const void* values,
                   std::size_t value_count) {
  const std::string what = "cannot write dataset '/" + name + "' to '" + writer.path + "'";
  Handle space = make_dataspace(dims, what);
  Handle dataset = checked(H5Dcreate2(writer.file, name.c_str(), file_type, space.get(),
                                      H5P_DEFAULT, writer.dataset_creation, H5P_DEFAULT),
                           H5Dclose, what);
  // Zero-size datasets are valid HDF5 (1.10.8 even accepts the null buffer an empty vector
  // yields), but some older releases reject H5Dwrite with a null buffer. There is nothing to
  // transfer anyway, so the call is skipped.
  if (value_count > 0) {
    check_status(H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values), what);
  }
}

std::vector<hsize_t> field_dims(std::vector<hsize_t> item_dims, int components) {
  if (components != 1) item_dims.push_back(static_cast<hsize_t>(components));
  return item_dims;
}

void write_attribute(const Writer& writer, const std::string& name, hid_t file_type,
                     hid_t memory_type, const std::vector<hsize_t>& dims, const void* value) {
  const std::string what = "cannot write attribute '" + name + "' to '" + writer.path + "'";
  Handle space = make_dataspace(dims, what);
  Handle attribute = checked(
      H5Acreate2(writer.file, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
      H5Aclose, what);
  check_status(H5Awrite(attribute.get(), memory_type, value), what);
}

void write_string_attribute(const Writer& writer, const std::string& name,
                            const std::string& value) {
  const std::string what = "cannot write attribute '" + name + "' to '" + writer.path + "'";
  Handle type = make_string_type(what);
  const char* text = value.c_str();
  write_attribute(writer, name, type.get(), type.get(), {}, &text);
}

void write_time_and_step(const Writer& writer, double time, std::int64_t step) {
  write_attribute(writer, "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, &time);
  write_attribute(writer, "step", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, &step);
}

/// Creates the temporary file, lets @p fill populate it, closes it and commits it under
/// @p path. Any failure removes the temporary file and leaves @p path as it was.
void write_hdf5_atomically(const std::string& path,
                           const std::function<void(const Writer&)>& fill) {
  ScopedHdf5ErrorSilencer silencer;
  const std::string tmp_path = temporary_path_for(path);
  try {
    {
      Handle creation = make_property_list(H5P_FILE_CREATE, path);
      // Tracking link creation order lets the reader return fields in the order written.
      check_status(
          H5Pset_link_creation_order(creation.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
          "cannot configure HDF5 file creation for '" + path + "'");
      Handle access = make_property_list(H5P_FILE_ACCESS, path);
      // A strong close releases the file descriptor even if some handle leaked, which must
      // hold before the file is renamed or unlinked.
      check_status(H5Pset_fclose_degree(access.get(), H5F_CLOSE_STRONG),
                   "cannot configure HDF5 file access for '" + path + "'");
      Handle dataset_creation = make_property_list(H5P_DATASET_CREATE, path);
      check_status(H5Pset_obj_track_times(dataset_creation.get(), false),
                   "cannot configure HDF5 dataset creation for '" + path + "'");

      Handle file = checked(
          H5Fcreate(tmp_path.c_str(), H5F_ACC_TRUNC, creation.get(), access.get()), H5Fclose,
          "cannot create temporary HDF5 file '" + tmp_path + "' for '" + path + "'");
      fill(Writer{file.get(), dataset_creation.get(), path});
      file.close_or_throw("cannot close temporary HDF5 file '" + tmp_path + "' for '" + path + "'");
    }
    commit_file(tmp_path, path);
  } catch (...) {
    ::unlink(tmp_path.c_str());
    throw;
  }
}

// ---------------------------------------------------------------------------------------------
// Reading

Handle open_file_for_reading(const std::string& path) {
  if (::access(path.c_str(), F_OK) != 0) {
    throw_format_error("cannot open HDF5 file '" + path + "': no such file");
  }
  Handle access = make_property_list(H5P_FILE_ACCESS, path);
  check_status(H5Pset_fclose_degree(access.get(), H5F_CLOSE_STRONG),
               "cannot configure HDF5 file access for '" + path + "'");
  return checked(H5Fopen(path.c_str(), H5F_ACC_RDONLY, access.get()), H5Fclose,
                 "cannot open HDF5 file '" + path + "' (not an HDF5 file, or corrupt)");
}

/// Names of the root group's links, in creation order when the file tracks it (files written
/// here do), otherwise alphabetically (e.g. files written by h5py with default settings).
std::vector<std::string> root_link_names(hid_t file, const std::string& path) {
  const std::string what = "cannot list the root group of '" + path + "'";
  H5_index_t index = H5_INDEX_NAME;
  {
    // Ask the root group itself: the file creation property list returned by
    // H5Fget_create_plist does not report the root group's link creation order.
    Handle root = checked(H5Gopen2(file, "/", H5P_DEFAULT), H5Gclose, what);
    Handle creation = checked(H5Gget_create_plist(root.get()), H5Pclose, what);
    unsigned flags = 0;
    check_status(H5Pget_link_creation_order(creation.get(), &flags), what);
    if ((flags & H5P_CRT_ORDER_INDEXED) != 0) index = H5_INDEX_CRT_ORDER;
  }
  H5G_info_t info;
  check_status(H5Gget_info(file, &info), what);
  std::vector<std::string> names;
  names.reserve(info.nlinks);
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t length =
        H5Lget_name_by_idx(file, ".", index, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (length < 0) throw_hdf5_error(what);
    std::string name(static_cast<std::size_t>(length) + 1, '\0');
    if (H5Lget_name_by_idx(file, ".", index, H5_ITER_INC, i, name.data(), name.size(),
                           H5P_DEFAULT) < 0) {
      throw_hdf5_error(what);
    }
    name.resize(static_cast<std::size_t>(length));
    names.push_back(std::move(name));
  }
  return names;
}

enum class ValueKind { kReal, kInteger, kOther };

struct DatasetShape {
  ValueKind kind = ValueKind::kOther;
  std::vector<hsize_t> dims;
};

std::string describe_dims(const std::vector<hsize_t>& dims) {
  std::string text = "(";
  for (std::size_t i = 0; i < dims.size(); ++i) {
    if (i > 0) text += ", ";
    text += std::to_string(dims[i]);
  }
  return text + ")";
}

DatasetShape shape_of(hid_t dataset, const std::string& what) {
  DatasetShape shape;
  Handle type = checked(H5Dget_type(dataset), H5Tclose, what);
  switch (H5Tget_class(type.get())) {
    case H5T_FLOAT:
      shape.kind = ValueKind::kReal;
      break;
    case H5T_INTEGER:
      shape.kind = ValueKind::kInteger;
      break;
    case H5T_NO_CLASS:
      throw_hdf5_error(what);
    default:
      shape.kind = ValueKind::kOther;
      break;
  }
  Handle space = checked(H5Dget_space(dataset), H5Sclose, what);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw_hdf5_error(what);
  shape.dims.resize(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(space.get(), shape.dims.data(), nullptr) < 0) {
    throw_hdf5_error(what);
  }
  return shape;
}

/// Opens the root object @p name if it is a dataset; returns an empty handle otherwise.
Handle open_dataset_if_any(hid_t file, const std::string& name, const std::string& path) {
  const std::string what = "cannot open '/" + name + "' in '" + path + "'";
  Handle object = checked(H5Oopen(file, name.c_str(), H5P_DEFAULT), H5Oclose, what);
  const H5I_type_t type = H5Iget_type(object.get());
  if (type == H5I_BADID) throw_hdf5_error(what);
  if (type != H5I_DATASET) return Handle();
  return object;
}

template <class Value>
std::vector<Value> read_values(hid_t dataset, hid_t memory_type, std::size_t count,
                               const std::string& what) {
  std::vector<Value> values(count);
  // Skipped for zero-size datasets for the same reason as in write_dataset.
  if (count > 0) {
    check_status(H5Dread(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), what);
  }
  return values;
}

/// Components of a field whose leading dimensions (the items) are @p item_rank long.
int components_of(const DatasetShape& shape, std::size_t item_rank, const std::string& what) {
  if (shape.dims.size() == item_rank) return 1;
  const hsize_t components = shape.dims.back();
  if (shape.dims.size() != item_rank + 1 || components < 1 ||
      components > static_cast<hsize_t>(std::numeric_limits<int>::max())) {
    throw_format_error(what + ": unexpected shape " + describe_dims(shape.dims));
  }
  return static_cast<int>(components);
}

bool has_link(hid_t file, const std::string& name, const std::string& path) {
  const htri_t exists = H5Lexists(file, name.c_str(), H5P_DEFAULT);
  if (exists < 0) throw_hdf5_error("cannot look up '/" + name + "' in '" + path + "'");
  return exists > 0;
}

Handle open_required_attribute(hid_t file, const std::string& name, const std::string& path,
                               hssize_t expected_count) {
  const std::string what = "cannot read attribute '" + name + "' of '" + path + "'";
  const htri_t exists = H5Aexists(file, name.c_str());
  if (exists < 0) throw_hdf5_error(what);
  if (exists == 0) throw_format_error("'" + path + "' has no root attribute '" + name + "'");
  Handle attribute = checked(H5Aopen(file, name.c_str(), H5P_DEFAULT), H5Aclose, what);
  Handle type = checked(H5Aget_type(attribute.get()), H5Tclose, what);
  const H5T_class_t type_class = H5Tget_class(type.get());
  Handle space = checked(H5Aget_space(attribute.get()), H5Sclose, what);
  const hssize_t count = H5Sget_simple_extent_npoints(space.get());
  if ((type_class != H5T_FLOAT && type_class != H5T_INTEGER) || count != expected_count) {
    throw_format_error(what + ": expected " + std::to_string(expected_count) + " numeric value(s)");
  }
  return attribute;
}

template <class Value>
void read_numeric_attribute(hid_t file, const std::string& name, hid_t memory_type, Value* values,
                            hssize_t count, const std::string& path) {
  Handle attribute = open_required_attribute(file, name, path, count);
  check_status(H5Aread(attribute.get(), memory_type, values),
               "cannot read attribute '" + name + "' of '" + path + "'");
}

/// Reads a single string value, variable- or fixed-length; returns false if the attribute is
/// not a single string (such attributes belong to someone else and are skipped).
bool read_string_attribute(hid_t file, const std::string& name, const std::string& path,
                           std::string& value) {
  const std::string what = "cannot read attribute '" + name + "' of '" + path + "'";
  Handle attribute = checked(H5Aopen(file, name.c_str(), H5P_DEFAULT), H5Aclose, what);
  Handle type = checked(H5Aget_type(attribute.get()), H5Tclose, what);
  if (H5Tget_class(type.get()) != H5T_STRING) return false;
  Handle space = checked(H5Aget_space(attribute.get()), H5Sclose, what);
  if (H5Sget_simple_extent_npoints(space.get()) != 1) return false;

  const htri_t variable = H5Tis_variable_str(type.get());
  if (variable < 0) throw_hdf5_error(what);
  if (variable > 0) {
    Handle memory_type = checked(H5Tcopy(H5T_C_S1), H5Tclose, what);
    check_status(H5Tset_size(memory_type.get(), H5T_VARIABLE), what);
    check_status(H5Tset_cset(memory_type.get(), H5Tget_cset(type.get())), what);
    char* text = nullptr;
    check_status(H5Aread(attribute.get(), memory_type.get(), &text), what);
    value = text != nullptr ? text : "";
    H5free_memory(text);  // allocated by the library, so it must be freed by the library
    return true;
  }
  const std::size_t size = H5Tget_size(type.get());
  if (size == 0) throw_hdf5_error(what);
  std::string buffer(size, '\0');
  check_status(H5Aread(attribute.get(), type.get(), buffer.data()), what);
  if (H5Tget_strpad(type.get()) == H5T_STR_SPACEPAD) {
    buffer.erase(buffer.find_last_not_of(' ') + 1);
  } else {
    buffer.resize(buffer.find('\0') == std::string::npos ? size : buffer.find('\0'));
  }
  value = std::move(buffer);
  return true;
}

std::vector<std::string> root_attribute_names(hid_t file, const std::string& path) {
  std::vector<std::string> names;
  auto collect = [](hid_t, const char* name, const H5A_info_t*, void* client) -> herr_t {
    static_cast<std::vector<std::string>*>(client)->emplace_back(name);
    return 0;
  };
  hsize_t position = 0;
  check_status(H5Aiterate2(file, H5_INDEX_NAME, H5_ITER_INC, &position, collect, &names),
               "cannot list the root attributes of '" + path + "'");
  return names;
}

}  // namespace

// -----------------------------------------------------------------------------------------------
// Particles

void write_particle_frame(const std::string& path, const ParticleFrame& frame) {
  validate_particle_frame(path, frame);
  write_hdf5_atomically(path, [&frame](const Writer& writer) {
    const std::vector<hsize_t> items{static_cast<hsize_t>(frame.n)};
    for (const RealField& field : frame.reals) {
      write_dataset(writer, field.name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                    field_dims(items, field.components), field.data.data(), field.data.size());
    }
    for (const IntField& field : frame.ints) {
      write_dataset(writer, field.name, H5T_STD_I64LE, H5T_NATIVE_INT64,
                    field_dims(items, field.components), field.data.data(), field.data.size());
    }
    write_time_and_step(writer, frame.time, frame.step);
    for (const auto& [key, value] : frame.attributes) write_string_attribute(writer, key, value);
    if (frame.contacts.size() > 0) {
      const std::string what = "cannot write group '/contacts' to '" + writer.path + "'";
      Handle group = checked(H5Gcreate2(writer.file, "contacts", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                             H5Gclose, what);
      const hsize_t m = static_cast<hsize_t>(frame.contacts.size());
      write_dataset(writer, "contacts/ids", H5T_STD_I64LE, H5T_NATIVE_INT64, {m, 2},
                    frame.contacts.ids.data(), frame.contacts.ids.size());
      write_dataset(writer, "contacts/spring", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {m, 3},
                    frame.contacts.spring.data(), frame.contacts.spring.size());
    }
  });
}

ParticleFrame read_particle_frame(const std::string& path) {
  ScopedHdf5ErrorSilencer silencer;
  Handle file = open_file_for_reading(path);
  ParticleFrame frame;

  if (!has_link(file.get(), "position", path)) {
    throw_format_error("'" + path + "' has no dataset '/position'");
  }
  {
    const std::string what = "dataset '/position' in '" + path + "'";
    Handle position = open_dataset_if_any(file.get(), "position", path);
    if (position.get() < 0) throw_format_error(what + " is not a dataset");
    const DatasetShape shape = shape_of(position.get(), "cannot inspect " + what);
    if (shape.kind != ValueKind::kReal || shape.dims.size() != 2 || shape.dims[1] != 3) {
      throw_format_error(what + " must be floating point with shape (n, 3), has shape " +
                         describe_dims(shape.dims));
    }
    frame.n = static_cast<std::size_t>(shape.dims[0]);
  }

  for (const std::string& name : root_link_names(file.get(), path)) {
    const std::string what = "dataset '/" + name + "' in '" + path + "'";
    Handle dataset = open_dataset_if_any(file.get(), name, path);
    if (dataset.get() < 0) continue;
    const DatasetShape shape = shape_of(dataset.get(), "cannot inspect " + what);
    if (shape.kind == ValueKind::kOther) continue;
    if (shape.dims.empty() || shape.dims[0] != frame.n) {
      throw_format_error(what + " has shape " + describe_dims(shape.dims) + ", expected " +
                         std::to_string(frame.n) + " items like '/position'");
    }
    const int components = components_of(shape, 1, what);
    const std::size_t count = checked_product(frame.n, static_cast<std::size_t>(components), what);
    if (shape.kind == ValueKind::kReal) {
      frame.reals.push_back(RealField{
          name, components,
          read_values<double>(dataset.get(), H5T_NATIVE_DOUBLE, count, "cannot read " + what)});
    } else {
      frame.ints.push_back(IntField{name, components,
                                    read_values<std::int64_t>(dataset.get(), H5T_NATIVE_INT64,
                                                              count, "cannot read " + what)});
    }
  }

  if (has_link(file.get(), "contacts", path)) {
    auto table = [&](const std::string& name, int components, hid_t memory_type, auto* out) {
      const std::string what = "dataset '/contacts/" + name + "' in '" + path + "'";
      if (!has_link(file.get(), "contacts/" + name, path)) throw_format_error("'" + path + "' has no " + what);
      Handle dataset = open_dataset_if_any(file.get(), "contacts/" + name, path);
      if (dataset.get() < 0) throw_format_error(what + " is not a dataset");
      const DatasetShape shape = shape_of(dataset.get(), "cannot inspect " + what);
      if (shape.dims.size() != 2 || shape.dims[1] != hsize_t(components))
        throw_format_error(what + " must have shape (m, " + std::to_string(components) + "), has " +
                           describe_dims(shape.dims));
      using Value = typename std::remove_pointer_t<decltype(out)>::value_type;
      *out = read_values<Value>(dataset.get(), memory_type, std::size_t(shape.dims[0]) * components,
                                "cannot read " + what);
    };
    table("ids", 2, H5T_NATIVE_INT64, &frame.contacts.ids);
    table("spring", 3, H5T_NATIVE_DOUBLE, &frame.contacts.spring);
    if (frame.contacts.spring.size() != 3 * frame.contacts.size())
      throw_format_error("'/contacts/ids' and '/contacts/spring' in '" + path + "' differ in length");
  }
  read_numeric_attribute(file.get(), "time", H5T_NATIVE_DOUBLE, &frame.time, 1, path);
  read_numeric_attribute(file.get(), "step", H5T_NATIVE_INT64, &frame.step, 1, path);
  for (const std::string& name : root_attribute_names(file.get(), path)) {
    if (name == "time" || name == "step") continue;
    std::string value;
    if (read_string_attribute(file.get(), name, path, value)) frame.attributes[name] = value;
  }
  file.close_or_throw("cannot close HDF5 file '" + path + "'");
  return frame;
}

// -----------------------------------------------------------------------------------------------
// Grids

void write_grid_frame(const std::string& path, const GridFrame& grid) {
  validate_grid_frame(path, grid);
  write_hdf5_atomically(path, [&grid](const Writer& writer) {
    // HDF5 dimensions are slowest-first, so the x-fastest memory layout is (nz, ny, nx).
    const std::vector<hsize_t> cells_zyx{static_cast<hsize_t>(grid.cells[2]),
                                         static_cast<hsize_t>(grid.cells[1]),
                                         static_cast<hsize_t>(grid.cells[0])};
    for (const RealField& field : grid.cell_fields) {
      write_dataset(writer, field.name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                    field_dims(cells_zyx, field.components), field.data.data(), field.data.size());
    }
    write_time_and_step(writer, grid.time, grid.step);
    const std::array<std::int64_t, 3> cells{grid.cells[0], grid.cells[1], grid.cells[2]};
    write_attribute(writer, "cells", H5T_STD_I64LE, H5T_NATIVE_INT64, {3}, cells.data());
    write_attribute(writer, "origin", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {3}, grid.origin.data());
    write_attribute(writer, "spacing", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {3}, grid.spacing.data());
  });
}

GridFrame read_grid_frame(const std::string& path) {
  ScopedHdf5ErrorSilencer silencer;
  Handle file = open_file_for_reading(path);
  GridFrame grid;

  read_numeric_attribute(file.get(), "time", H5T_NATIVE_DOUBLE, &grid.time, 1, path);
  read_numeric_attribute(file.get(), "step", H5T_NATIVE_INT64, &grid.step, 1, path);
  std::array<std::int64_t, 3> cells{};
  read_numeric_attribute(file.get(), "cells", H5T_NATIVE_INT64, cells.data(), 3, path);
  for (int axis = 0; axis < 3; ++axis) {
    if (cells[axis] < 1 || cells[axis] > std::numeric_limits<int>::max()) {
      throw_format_error("attribute 'cells' of '" + path + "' has invalid value " +
                         std::to_string(cells[axis]));
    }
    grid.cells[axis] = static_cast<int>(cells[axis]);
  }
  read_numeric_attribute(file.get(), "origin", H5T_NATIVE_DOUBLE, grid.origin.data(), 3, path);
  read_numeric_attribute(file.get(), "spacing", H5T_NATIVE_DOUBLE, grid.spacing.data(), 3, path);

  const std::size_t total_cells = cell_count(grid.cells, path);
  const std::vector<hsize_t> cells_zyx{static_cast<hsize_t>(grid.cells[2]),
                                       static_cast<hsize_t>(grid.cells[1]),
                                       static_cast<hsize_t>(grid.cells[0])};
  for (const std::string& name : root_link_names(file.get(), path)) {
    const std::string what = "dataset '/" + name + "' in '" + path + "'";
    Handle dataset = open_dataset_if_any(file.get(), name, path);
    if (dataset.get() < 0) continue;
    const DatasetShape shape = shape_of(dataset.get(), "cannot inspect " + what);
    if (shape.kind != ValueKind::kReal) continue;
    if (shape.dims.size() < 3 ||
        !std::equal(cells_zyx.begin(), cells_zyx.end(), shape.dims.begin())) {
      throw_format_error(what + " has shape " + describe_dims(shape.dims) + ", expected " +
                         describe_dims(cells_zyx) + " cells (nz, ny, nx) first");
    }
    const int components = components_of(shape, 3, what);
    const std::size_t count =
        checked_product(total_cells, static_cast<std::size_t>(components), what);
    grid.cell_fields.push_back(RealField{
        name, components,
        read_values<double>(dataset.get(), H5T_NATIVE_DOUBLE, count, "cannot read " + what)});
  }
  file.close_or_throw("cannot close HDF5 file '" + path + "'");
  return grid;
}

}  // namespace shoal::io
