#include "io/xdmf.hpp"

#include <cmath>
#include <limits>
#include <locale>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "io/atomic_file.hpp"

namespace shoal::io {
namespace {

using detail::XdmfFieldDescription;

std::string escape_xml(const std::string& text) {
  std::string escaped;
  escaped.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        escaped += "&amp;";
        break;
      case '<':
        escaped += "&lt;";
        break;
      case '>':
        escaped += "&gt;";
        break;
      case '"':
        escaped += "&quot;";
        break;
      case '\'':
        escaped += "&apos;";
        break;
      default:
        escaped += c;
    }
  }
  return escaped;
}

/// Shortest decimal text that reads back as exactly @p value. The classic locale keeps the
/// decimal point a '.' even if the application switched LC_NUMERIC.
std::string format_double(double value) {
  std::string text;
  for (int precision = 15; precision <= std::numeric_limits<double>::max_digits10; ++precision) {
    std::ostringstream out;
    out.imbue(std::locale::classic());
    out.precision(precision);
    out << value;
    text = out.str();
    std::istringstream in(text);
    in.imbue(std::locale::classic());
    double parsed = 0;
    if (in >> parsed && parsed == value) break;
  }
  return text;
}

void require_finite(double value, const std::string& what, const std::string& xmf_path) {
  if (!std::isfinite(value)) {
    throw std::runtime_error("shoal::io: " + what + " for '" + xmf_path + "' is not finite");
  }
}

XdmfFieldDescription describe_field(const std::string& name, int components, bool is_integer,
                                    const std::string& xmf_path) {
  if (components < 1) {
    throw std::runtime_error("shoal::io: field '" + name + "' for '" + xmf_path + "' has " +
                             std::to_string(components) + " components (need at least 1)");
  }
  return XdmfFieldDescription{name, components, is_integer};
}

const char* attribute_type_for(int components) {
  switch (components) {
    case 1:
      return "Scalar";
    case 3:
      return "Vector";
    case 9:
      return "Tensor";
    default:
      return "Matrix";
  }
}

/// Space-separated XDMF dimension list, e.g. "17 3".
template <class Container>
std::string join_dims(const Container& dims) {
  std::string text;
  for (const auto dim : dims) {
    if (!text.empty()) text += ' ';
    text += std::to_string(dim);
  }
  return text;
}

std::string hdf_data_item(const std::string& h5_file, const std::string& dataset, bool is_integer,
                          const std::string& dims) {
  return std::string("<DataItem Format=\"HDF\" NumberType=\"") + (is_integer ? "Int" : "Float") +
         "\" Precision=\"8\" Dimensions=\"" + dims + "\">" + escape_xml(h5_file + ":/" + dataset) +
         "</DataItem>";
}

void write_attribute(std::ostringstream& xml, const std::string& h5_file,
                     const XdmfFieldDescription& field, const std::string& center,
                     std::vector<std::size_t> dims) {
  if (field.components != 1) dims.push_back(static_cast<std::size_t>(field.components));
  xml << "        <Attribute Name=\"" << escape_xml(field.name) << "\" AttributeType=\""
      << attribute_type_for(field.components) << "\" Center=\"" << center << "\">\n"
      << "          " << hdf_data_item(h5_file, field.name, field.is_integer, join_dims(dims))
      << "\n        </Attribute>\n";
}

void write_document_start(std::ostringstream& xml, const std::string& collection_name) {
  xml << "<?xml version=\"1.0\" ?>\n"
      << "<Xdmf Version=\"3.0\">\n"
      << "  <Domain>\n"
      << "    <Grid Name=\"" << collection_name
      << "\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
}

void write_document_end(std::ostringstream& xml) {
  xml << "    </Grid>\n"
      << "  </Domain>\n"
      << "</Xdmf>\n";
}

}  // namespace

// -----------------------------------------------------------------------------------------------
// Particles

XdmfParticleSeries::XdmfParticleSeries(std::string xmf_path) : xmf_path_(std::move(xmf_path)) {}

void XdmfParticleSeries::add(const std::string& h5_file_relative_to_xmf,
                             const ParticleFrame& frame) {
  require_finite(frame.time, "time of step " + std::to_string(frame.step), xmf_path_);
  Step step{h5_file_relative_to_xmf, frame.time, frame.step, frame.n, {}};
  bool has_position = false;
  for (const RealField& field : frame.reals) {
    if (field.name == "position") {
      has_position = field.components == 3;
      continue;
    }
    step.fields.push_back(describe_field(field.name, field.components, false, xmf_path_));
  }
  for (const IntField& field : frame.ints) {
    step.fields.push_back(describe_field(field.name, field.components, true, xmf_path_));
  }
  if (!has_position) {
    throw std::runtime_error("shoal::io: particle frame '" + h5_file_relative_to_xmf + "' for '" +
                             xmf_path_ + "' has no 3-component real field 'position'");
  }
  steps_.push_back(std::move(step));
}

void XdmfParticleSeries::write() const {
  std::ostringstream xml;
  xml.imbue(std::locale::classic());
  write_document_start(xml, "particles");
  for (const Step& step : steps_) {
    const std::string n = std::to_string(step.n);
    xml << "      <Grid Name=\"step_" << step.step << "\" GridType=\"Uniform\">\n"
        << "        <Time Value=\"" << format_double(step.time) << "\"/>\n"
        << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\"/>\n"
        << "        <Geometry GeometryType=\"XYZ\">\n"
        << "          " << hdf_data_item(step.h5_file, "position", false, n + " 3") << "\n"
        << "        </Geometry>\n";
    for (const XdmfFieldDescription& field : step.fields) {
      write_attribute(xml, step.h5_file, field, "Node", {step.n});
    }
    xml << "      </Grid>\n";
  }
  write_document_end(xml);
  write_text_file_atomic(xmf_path_, xml.str());
}

// -----------------------------------------------------------------------------------------------
// Grids

XdmfGridSeries::XdmfGridSeries(std::string xmf_path) : xmf_path_(std::move(xmf_path)) {}

void XdmfGridSeries::add(const std::string& h5_file_relative_to_xmf, const GridFrame& grid) {
  const std::string what = "grid frame '" + h5_file_relative_to_xmf + "'";
  require_finite(grid.time, "time of " + what, xmf_path_);
  for (int axis = 0; axis < 3; ++axis) {
    if (grid.cells[axis] < 1) {
      throw std::runtime_error("shoal::io: " + what + " for '" + xmf_path_ + "' has " +
                               std::to_string(grid.cells[axis]) + " cells along axis " +
                               std::to_string(axis) + " (need at least 1)");
    }
    require_finite(grid.origin[axis], "origin of " + what, xmf_path_);
    require_finite(grid.spacing[axis], "spacing of " + what, xmf_path_);
  }
  Step step{
      h5_file_relative_to_xmf, grid.time, grid.step, grid.cells, grid.origin, grid.spacing, {}};
  for (const RealField& field : grid.cell_fields) {
    step.fields.push_back(describe_field(field.name, field.components, false, xmf_path_));
  }
  steps_.push_back(std::move(step));
}

void XdmfGridSeries::write() const {
  std::ostringstream xml;
  xml.imbue(std::locale::classic());
  write_document_start(xml, "fluid");
  for (const Step& step : steps_) {
    // XDMF wants z, y, x; GridFrame stores x, y, z.
    const std::array<int, 3> points_zyx{step.cells[2] + 1, step.cells[1] + 1, step.cells[0] + 1};
    const std::vector<std::size_t> cells_zyx{static_cast<std::size_t>(step.cells[2]),
                                             static_cast<std::size_t>(step.cells[1]),
                                             static_cast<std::size_t>(step.cells[0])};
    const std::string origin_zyx = format_double(step.origin[2]) + " " +
                                   format_double(step.origin[1]) + " " +
                                   format_double(step.origin[0]);
    const std::string spacing_zyx = format_double(step.spacing[2]) + " " +
                                    format_double(step.spacing[1]) + " " +
                                    format_double(step.spacing[0]);
    xml << "      <Grid Name=\"step_" << step.step << "\" GridType=\"Uniform\">\n"
        << "        <Time Value=\"" << format_double(step.time) << "\"/>\n"
        << "        <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"" << join_dims(points_zyx)
        << "\"/>\n"
        << "        <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n"
        << "          <DataItem Format=\"XML\" NumberType=\"Float\" Precision=\"8\" "
           "Dimensions=\"3\">"
        << origin_zyx << "</DataItem>\n"
        << "          <DataItem Format=\"XML\" NumberType=\"Float\" Precision=\"8\" "
           "Dimensions=\"3\">"
        << spacing_zyx << "</DataItem>\n"
        << "        </Geometry>\n";
    for (const XdmfFieldDescription& field : step.fields) {
      write_attribute(xml, step.h5_file, field, "Cell", cells_zyx);
    }
    xml << "      </Grid>\n";
  }
  write_document_end(xml);
  write_text_file_atomic(xmf_path_, xml.str());
}

}  // namespace shoal::io
