// HDF5 snapshots of particle and grid state, one self-describing file per output step.
//
// Only the HDF5 C API is used and all data is host data: device-side callers copy to host first,
// which keeps this module free of Kokkos and usable from tools and tests.
//
// Particle file layout (every object at the root group):
//   /<field>     float64 or int64 dataset, shape (n) if components == 1 else (n, components)
//   /position    mandatory float64 (n, 3) dataset, used as the XDMF geometry
//   @time        float64 scalar attribute
//   @step        int64 scalar attribute
//   @<key>       UTF-8 variable-length string attribute, one per ParticleFrame::attributes entry
//   /contacts/   optional group: ids int64 (m, 2), spring float64 (m, 3) (ContactTable)
//
// Grid file layout: cell-centred fields as float64 datasets shaped (nz, ny, nx) or
// (nz, ny, nx, components), i.e. C order with x varying fastest. Root attributes @time, @step,
// @cells (int64[3]), @origin (float64[3]) and @spacing (float64[3]), all three in x, y, z order.
//
// Datasets are written in field order and files track link creation order, so reading a file
// returns the fields in the order they were written.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace shoal::io {

/// @brief A named floating-point field, row-major: value c of item i is data[i * components + c].
struct RealField {
  std::string name;
  int components = 1;
  std::vector<double> data;
};

/// @brief A named integer field (ids, types, flags), laid out like RealField.
struct IntField {
  std::string name;
  int components = 1;
  std::vector<std::int64_t> data;
};

/// @brief Pairs beside the per-grain fields: the grain–grain contact springs of a packing.
///
/// Contact c joins the grains with global ids ids[2c] and ids[2c + 1] (the first the smaller);
/// its tangential spring (the first grain's displacement relative to the second, m) is
/// spring[3c..3c+2]. Stored as /contacts/ids int64 (m, 2) and /contacts/spring float64 (m, 3).
struct ContactTable {
  std::vector<std::int64_t> ids;
  std::vector<double> spring;
  std::size_t size() const { return ids.size() / 2; }
};

/// @brief One output step of the particle state.
///
/// Every field holds n * components values. `reals` must contain "position" with 3 components.
/// Field names are non-empty, unique across reals and ints, and contain no '/'. `attributes`
/// must not use the reserved keys "time" and "step", and values must not contain NUL bytes.
struct ParticleFrame {
  double time = 0;
  std::int64_t step = 0;
  std::size_t n = 0;
  std::vector<RealField> reals;
  std::vector<IntField> ints;
  std::map<std::string, std::string> attributes;  ///< String attributes on the root group.
  ContactTable contacts;  ///< Optional (a packing's springs); written only when non-empty.
};

/// @brief One output step of cell-centred fluid fields on a uniform Cartesian grid.
///
/// cells, origin and spacing are in x, y, z order. A field value for cell (i, j, k), component c
/// is data[((k * cells[1] + j) * cells[0] + i) * components + c]: C order of an array
/// [nz][ny][nx][components], x fastest in memory. All cell counts must be at least 1.
struct GridFrame {
  double time = 0;
  std::int64_t step = 0;
  std::array<int, 3> cells{};
  std::array<double, 3> origin{};   ///< Position of the low corner of cell (0, 0, 0).
  std::array<double, 3> spacing{};  ///< Cell edge lengths dx, dy, dz.
  std::vector<RealField> cell_fields;
};

/// @brief Writes @p frame to @p path atomically (temporary_path_for(path), then commit_file).
///
/// The frame is validated before anything touches the disk; on any failure an existing file at
/// @p path is left unchanged and no temporary file remains.
/// @throws std::runtime_error("shoal::io: ...") naming the path (and the field, if one is bad).
void write_particle_frame(const std::string& path, const ParticleFrame& frame);

/// @brief Reads a file written by write_particle_frame (or any file following the same layout).
///
/// Floating-point datasets become reals and integer datasets become ints (converted to double
/// and int64 on read); other root objects are ignored, as are non-string root attributes other
/// than time and step.
/// @throws std::runtime_error("shoal::io: ...") naming the file, and the dataset or attribute,
///         when the file cannot be opened, /position or @time/@step is missing, or a dataset's
///         shape does not match the particle count.
ParticleFrame read_particle_frame(const std::string& path);

/// @brief Writes @p grid to @p path atomically; same failure guarantees as write_particle_frame.
/// @throws std::runtime_error("shoal::io: ...") naming the path (and the field, if one is bad).
void write_grid_frame(const std::string& path, const GridFrame& grid);

/// @brief Reads a file written by write_grid_frame; every float dataset becomes a cell field.
/// @throws std::runtime_error("shoal::io: ...") naming the file and the offending dataset or
///         attribute.
GridFrame read_grid_frame(const std::string& path);

}  // namespace shoal::io
