// XDMF 3 descriptions of HDF5 snapshot series, so ParaView (Xdmf3 readers) and VisIt can open a
// whole run as one time-dependent data set. Only metadata lives here: the .xmf file points at
// datasets inside the HDF5 files written by write_particle_frame / write_grid_frame.
//
// Both series rewrite the complete .xmf atomically on every write(), so a viewer opening the file
// while the simulation runs always sees a well-formed document listing every finished step.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "io/hdf5_io.hpp"

namespace shoal::io {

namespace detail {

/// What the XML needs to know about one field: everything but its values.
struct XdmfFieldDescription {
  std::string name;
  int components = 1;
  bool is_integer = false;
};

}  // namespace detail

/// @brief A temporal collection of Polyvertex grids, one per particle frame.
///
/// Each step's geometry is the frame's /position dataset; every other field becomes a
/// node-centred attribute (Scalar for 1 component, Vector for 3, Tensor for 9, Matrix otherwise).
class XdmfParticleSeries {
 public:
  /// @brief Starts an empty series that write() will store at @p xmf_path.
  explicit XdmfParticleSeries(std::string xmf_path);

  /// @brief Records one step: time, step number, particle count and field layout, not the data.
  ///
  /// @p h5_file_relative_to_xmf is written verbatim into the XML; viewers resolve it relative to
  /// the directory of the .xmf file.
  /// @throws std::runtime_error("shoal::io: ...") if the frame has no 3-component real field
  ///         "position", a field has fewer than 1 component, or the time is not finite.
  void add(const std::string& h5_file_relative_to_xmf, const ParticleFrame& frame);

  /// @brief Rewrites the whole .xmf with every step added so far (write_text_file_atomic).
  /// @throws std::runtime_error("shoal::io: ...") if the file cannot be written.
  void write() const;

 private:
  struct Step {
    std::string h5_file;
    double time = 0;
    std::int64_t step = 0;
    std::size_t n = 0;
    std::vector<detail::XdmfFieldDescription> fields;  // "position" excluded: it is the geometry
  };

  std::string xmf_path_;
  std::vector<Step> steps_;
};

/// @brief A temporal collection of uniform Cartesian grids (3DCoRectMesh), one per grid frame.
///
/// The topology has cells + 1 points per axis, the geometry is ORIGIN_DXDYDZ, and every field is
/// a cell-centred attribute. XDMF lists dimensions, origin and spacing slowest-first, i.e. in
/// z, y, x order; the conversion from GridFrame's x, y, z order happens here.
class XdmfGridSeries {
 public:
  /// @brief Starts an empty series that write() will store at @p xmf_path.
  explicit XdmfGridSeries(std::string xmf_path);

  /// @brief Records one step: time, step number, grid geometry and field layout, not the data.
  ///
  /// @p h5_file_relative_to_xmf is written verbatim into the XML; viewers resolve it relative to
  /// the directory of the .xmf file.
  /// @throws std::runtime_error("shoal::io: ...") if a cell count is below 1, a field has fewer
  ///         than 1 component, or time, origin or spacing is not finite.
  void add(const std::string& h5_file_relative_to_xmf, const GridFrame& grid);

  /// @brief Rewrites the whole .xmf with every step added so far (write_text_file_atomic).
  /// @throws std::runtime_error("shoal::io: ...") if the file cannot be written.
  void write() const;

 private:
  struct Step {
    std::string h5_file;
    double time = 0;
    std::int64_t step = 0;
    std::array<int, 3> cells{};
    std::array<double, 3> origin{};
    std::array<double, 3> spacing{};
    std::vector<detail::XdmfFieldDescription> fields;
  };

  std::string xmf_path_;
  std::vector<Step> steps_;
};

}  // namespace shoal::io
