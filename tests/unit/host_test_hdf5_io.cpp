// Round trips and failure behaviour of the HDF5 snapshot files, the atomic file helpers and the
// XDMF series writers. Pure host code: no Kokkos.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/atomic_file.hpp"
#include "io/hdf5_io.hpp"
#include "io/xdmf.hpp"

namespace shoal::io {
namespace {

namespace fs = std::filesystem;

/// Gives every test its own empty directory, so leftover temporary files are easy to spot.
class IoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "shoal_io_test.XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    directory_ = pattern;
  }
  void TearDown() override { fs::remove_all(directory_); }

  std::string path(const std::string& name) const { return (directory_ / name).string(); }

  /// Names of all entries in the test directory, hidden ones included.
  std::vector<std::string> directory_listing() const {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(directory_)) {
      names.push_back(entry.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  }

  fs::path directory_;
};

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream content;
  content << in.rdbuf();
  return content.str();
}

std::size_t count_occurrences(const std::string& text, const std::string& pattern) {
  std::size_t count = 0;
  for (std::size_t at = text.find(pattern); at != std::string::npos;
       at = text.find(pattern, at + pattern.size())) {
    ++count;
  }
  return count;
}

/// Message of the std::runtime_error thrown by @p action, or "" if it did not throw one.
template <class Action>
std::string error_message_of(Action&& action) {
  try {
    action();
  } catch (const std::runtime_error& error) {
    return error.what();
  }
  return "";
}

/// Exact comparison by bit pattern, so NaN payloads and the sign of zero count too.
void expect_bitwise_equal(const std::vector<double>& expected, const std::vector<double>& actual,
                          const std::string& field) {
  ASSERT_EQ(expected.size(), actual.size()) << field;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(0, std::memcmp(&expected[i], &actual[i], sizeof(double)))
        << field << "[" << i << "]: " << expected[i] << " vs " << actual[i];
  }
}

/// Values that a lossy conversion would change: non-terminating binary fractions, extremes,
/// subnormals, signed zero, infinities and NaN.
double awkward_value(std::size_t index) {
  static const double special[] = {0.1,
                                   -0.0,
                                   std::numeric_limits<double>::denorm_min(),
                                   std::numeric_limits<double>::max(),
                                   -std::numeric_limits<double>::infinity(),
                                   std::numeric_limits<double>::quiet_NaN(),
                                   1.0 / 3.0};
  const std::size_t special_count = sizeof(special) / sizeof(special[0]);
  if (index < special_count) return special[index];
  return std::ldexp(static_cast<double>(index) * 0.7071067811865476,
                    static_cast<int>(index % 40) - 20);
}

ParticleFrame make_particle_frame(std::size_t n) {
  ParticleFrame frame;
  frame.time = 0.1 * 3.0;
  frame.step = 1234567890123;
  frame.n = n;
  auto real_field = [n](const std::string& name, int components, std::size_t seed) {
    RealField field{name, components, {}};
    for (std::size_t i = 0; i < n * components; ++i) field.data.push_back(awkward_value(i + seed));
    return field;
  };
  // Deliberately not alphabetical, so the test sees whether field order survives.
  frame.reals.push_back(real_field("velocity", 3, 3));
  frame.reals.push_back(real_field("position", 3, 0));
  frame.reals.push_back(real_field("radius", 1, 5));
  frame.reals.push_back(real_field("stress", 6, 11));
  IntField id{"id", 1, {}};
  IntField cell{"cell", 2, {}};
  for (std::size_t i = 0; i < n; ++i) {
    id.data.push_back(i == 0 ? std::numeric_limits<std::int64_t>::min()
                             : static_cast<std::int64_t>(i) * 1000000007);
    cell.data.push_back(std::numeric_limits<std::int64_t>::max() - static_cast<std::int64_t>(i));
    cell.data.push_back(-static_cast<std::int64_t>(i));
  }
  frame.ints = {id, cell};
  frame.attributes = {{"code", "shoal"}, {"empty", ""}, {"units", "SI, length in \xc2\xb5m"}};
  return frame;
}

void expect_same_particle_frame(const ParticleFrame& expected, const ParticleFrame& actual) {
  EXPECT_EQ(0, std::memcmp(&expected.time, &actual.time, sizeof(double)));
  EXPECT_EQ(expected.step, actual.step);
  EXPECT_EQ(expected.n, actual.n);
  ASSERT_EQ(expected.reals.size(), actual.reals.size());
  for (std::size_t f = 0; f < expected.reals.size(); ++f) {
    EXPECT_EQ(expected.reals[f].name, actual.reals[f].name);
    EXPECT_EQ(expected.reals[f].components, actual.reals[f].components) << expected.reals[f].name;
    expect_bitwise_equal(expected.reals[f].data, actual.reals[f].data, expected.reals[f].name);
  }
  ASSERT_EQ(expected.ints.size(), actual.ints.size());
  for (std::size_t f = 0; f < expected.ints.size(); ++f) {
    EXPECT_EQ(expected.ints[f].name, actual.ints[f].name);
    EXPECT_EQ(expected.ints[f].components, actual.ints[f].components) << expected.ints[f].name;
    EXPECT_EQ(expected.ints[f].data, actual.ints[f].data) << expected.ints[f].name;
  }
  EXPECT_EQ(expected.attributes, actual.attributes);
}

std::vector<hsize_t> dataset_dims(const std::string& file_path, const std::string& dataset) {
  const hid_t file = H5Fopen(file_path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t data = H5Dopen2(file, dataset.c_str(), H5P_DEFAULT);
  const hid_t space = H5Dget_space(data);
  std::vector<hsize_t> dims(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  H5Sclose(space);
  H5Dclose(data);
  H5Fclose(file);
  return dims;
}

// -----------------------------------------------------------------------------------------------
// Particle frames

class ParticleRoundTrip : public IoTest, public ::testing::WithParamInterface<std::size_t> {};

TEST_P(ParticleRoundTrip, EveryValueSurvivesExactly) {
  const ParticleFrame written = make_particle_frame(GetParam());
  const std::string file = path("particles.h5");
  write_particle_frame(file, written);
  expect_same_particle_frame(written, read_particle_frame(file));

  EXPECT_EQ((std::vector<hsize_t>{GetParam(), 3}), dataset_dims(file, "/position"));
  EXPECT_EQ((std::vector<hsize_t>{GetParam()}), dataset_dims(file, "/radius"));
  EXPECT_EQ((std::vector<hsize_t>{GetParam(), 2}), dataset_dims(file, "/cell"));
}

INSTANTIATE_TEST_SUITE_P(ParticleCounts, ParticleRoundTrip, ::testing::Values(0, 1, 17));

TEST_F(IoTest, MissingFileThrowsNamingThePath) {
  const std::string file = path("does_not_exist.h5");
  const std::string message = error_message_of([&] { read_particle_frame(file); });
  EXPECT_NE(message.find(file), std::string::npos) << message;
  EXPECT_EQ(message.rfind("shoal::io: ", 0), 0u) << message;
  EXPECT_NE(error_message_of([&] { read_grid_frame(file); }).find(file), std::string::npos);
}

TEST_F(IoTest, NonHdf5FileThrowsNamingThePath) {
  const std::string file = path("garbage.h5");
  write_text_file_atomic(file, "this is not an HDF5 file\n");
  const std::string message = error_message_of([&] { read_particle_frame(file); });
  EXPECT_NE(message.find(file), std::string::npos) << message;
}

TEST_F(IoTest, FileWithoutPositionThrowsNamingPathAndDataset) {
  const std::string file = path("no_position.h5");
  {
    const hid_t handle = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t dims[1] = {2};
    const double radius[2] = {1.0, 2.0};
    const hid_t space = H5Screate_simple(1, dims, nullptr);
    const hid_t data =
        H5Dcreate2(handle, "radius", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(data, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, radius);
    H5Dclose(data);
    H5Sclose(space);
    H5Fclose(handle);
  }
  const std::string message = error_message_of([&] { read_particle_frame(file); });
  EXPECT_NE(message.find(file), std::string::npos) << message;
  EXPECT_NE(message.find("/position"), std::string::npos) << message;
}

TEST_F(IoTest, DatasetWithWrongLengthThrowsNamingTheDataset) {
  const std::string file = path("mismatch.h5");
  write_particle_frame(file, make_particle_frame(4));
  {
    const hid_t handle = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hsize_t dims[1] = {3};
    const double values[3] = {1, 2, 3};
    const hid_t space = H5Screate_simple(1, dims, nullptr);
    const hid_t data = H5Dcreate2(handle, "short_field", H5T_IEEE_F64LE, space, H5P_DEFAULT,
                                  H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(data, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values);
    H5Dclose(data);
    H5Sclose(space);
    H5Fclose(handle);
  }
  const std::string message = error_message_of([&] { read_particle_frame(file); });
  EXPECT_NE(message.find(file), std::string::npos) << message;
  EXPECT_NE(message.find("/short_field"), std::string::npos) << message;
}

TEST_F(IoTest, InvalidParticleFramesAreRejectedBeforeWriting) {
  const std::string file = path("invalid.h5");
  ParticleFrame no_position = make_particle_frame(2);
  no_position.reals.erase(no_position.reals.begin() + 1);
  EXPECT_THROW(write_particle_frame(file, no_position), std::runtime_error);

  ParticleFrame duplicate = make_particle_frame(2);
  duplicate.ints[0].name = "radius";
  EXPECT_THROW(write_particle_frame(file, duplicate), std::runtime_error);

  ParticleFrame reserved = make_particle_frame(2);
  reserved.attributes["time"] = "now";
  EXPECT_THROW(write_particle_frame(file, reserved), std::runtime_error);

  ParticleFrame slash = make_particle_frame(2);
  slash.reals[0].name = "a/b";
  EXPECT_THROW(write_particle_frame(file, slash), std::runtime_error);

  EXPECT_TRUE(directory_listing().empty());
}

// -----------------------------------------------------------------------------------------------
// Grid frames

TEST_F(IoTest, GridFrameRoundTripKeepsXFastestLayout) {
  GridFrame written;
  written.time = 2.5e-3;
  written.step = 42;
  written.cells = {3, 4, 5};
  written.origin = {-1.0, 0.25, 1.0 / 3.0};
  written.spacing = {0.1, 0.2, 0.3};
  const auto cell_value = [](int i, int j, int k) { return 100.0 * k + 10.0 * j + i + 0.5; };
  RealField pressure{"pressure", 1, {}};
  RealField velocity{"velocity", 3, {}};
  for (int k = 0; k < 5; ++k) {
    for (int j = 0; j < 4; ++j) {
      for (int i = 0; i < 3; ++i) {
        pressure.data.push_back(cell_value(i, j, k));
        for (int c = 0; c < 3; ++c) velocity.data.push_back(cell_value(i, j, k) * (c + 1));
      }
    }
  }
  written.cell_fields = {pressure, velocity};

  const std::string file = path("fluid.h5");
  write_grid_frame(file, written);
  const GridFrame read = read_grid_frame(file);

  EXPECT_EQ(written.time, read.time);
  EXPECT_EQ(written.step, read.step);
  EXPECT_EQ(written.cells, read.cells);
  EXPECT_EQ(written.origin, read.origin);
  EXPECT_EQ(written.spacing, read.spacing);
  ASSERT_EQ(2u, read.cell_fields.size());
  for (std::size_t f = 0; f < 2; ++f) {
    EXPECT_EQ(written.cell_fields[f].name, read.cell_fields[f].name);
    EXPECT_EQ(written.cell_fields[f].components, read.cell_fields[f].components);
    expect_bitwise_equal(written.cell_fields[f].data, read.cell_fields[f].data,
                         written.cell_fields[f].name);
  }
  // HDF5 dims are slowest first: (nz, ny, nx[, c]).
  EXPECT_EQ((std::vector<hsize_t>{5, 4, 3}), dataset_dims(file, "/pressure"));
  EXPECT_EQ((std::vector<hsize_t>{5, 4, 3, 3}), dataset_dims(file, "/velocity"));
  // Cell (i=2, j=1, k=3) sits at ((k * ny + j) * nx + i).
  EXPECT_EQ(cell_value(2, 1, 3), read.cell_fields[0].data[(3 * 4 + 1) * 3 + 2]);
}

TEST_F(IoTest, GridWithoutCellsIsRejected) {
  GridFrame grid;
  grid.cells = {3, 0, 5};
  EXPECT_THROW(write_grid_frame(path("empty_grid.h5"), grid), std::runtime_error);
  EXPECT_TRUE(directory_listing().empty());
}

// -----------------------------------------------------------------------------------------------
// Atomic replacement

TEST_F(IoTest, TemporaryPathIsAHiddenSiblingNamedAfterTheProcess) {
  const std::string pid = std::to_string(::getpid());
  EXPECT_EQ("dir/sub/.out.h5.tmp." + pid, temporary_path_for("dir/sub/out.h5"));
  EXPECT_EQ(".out.h5.tmp." + pid, temporary_path_for("out.h5"));
  EXPECT_EQ("/.x.tmp." + pid, temporary_path_for("/x"));
  EXPECT_THROW(temporary_path_for("dir/"), std::runtime_error);
}

TEST_F(IoTest, AtomicWriteLeavesOnlyTheFinalFile) {
  const std::string file = path("frame.h5");
  write_particle_frame(file, make_particle_frame(5));
  EXPECT_EQ(std::vector<std::string>{"frame.h5"}, directory_listing());

  const ParticleFrame second = make_particle_frame(7);
  write_particle_frame(file, second);
  EXPECT_EQ(std::vector<std::string>{"frame.h5"}, directory_listing());
  expect_same_particle_frame(second, read_particle_frame(file));
}

TEST_F(IoTest, FailedWriteKeepsTheExistingFile) {
  const std::string file = path("frame.h5");
  const ParticleFrame original = make_particle_frame(3);
  write_particle_frame(file, original);

  ParticleFrame broken = make_particle_frame(9);
  broken.reals[2].data.pop_back();
  const std::string message = error_message_of([&] { write_particle_frame(file, broken); });
  EXPECT_NE(message.find(file), std::string::npos) << message;
  EXPECT_NE(message.find("radius"), std::string::npos) << message;

  EXPECT_EQ(std::vector<std::string>{"frame.h5"}, directory_listing());
  expect_same_particle_frame(original, read_particle_frame(file));
}

TEST_F(IoTest, FailedRenameRemovesTheTemporaryFile) {
  // A directory cannot be replaced by a file, so the final rename fails after the data is written.
  const std::string blocked = path("blocked.h5");
  fs::create_directory(blocked);
  const std::string message =
      error_message_of([&] { write_particle_frame(blocked, make_particle_frame(2)); });
  EXPECT_NE(message.find(blocked), std::string::npos) << message;
  EXPECT_EQ(std::vector<std::string>{"blocked.h5"}, directory_listing());

  EXPECT_THROW(write_text_file_atomic(blocked, "text"), std::runtime_error);
  EXPECT_EQ(std::vector<std::string>{"blocked.h5"}, directory_listing());
}

TEST_F(IoTest, WriteIntoMissingDirectoryThrowsNamingThePath) {
  const std::string file = path("missing_dir/frame.h5");
  EXPECT_NE(
      error_message_of([&] { write_particle_frame(file, make_particle_frame(1)); }).find(file),
      std::string::npos);
  EXPECT_NE(error_message_of([&] { write_text_file_atomic(file, "x"); }).find(file),
            std::string::npos);
  EXPECT_TRUE(directory_listing().empty());
}

TEST_F(IoTest, TextFileIsReplacedAtomically) {
  const std::string file = path("notes.txt");
  write_text_file_atomic(file, "first");
  write_text_file_atomic(file, std::string("second\0with nul", 15));
  EXPECT_EQ(std::string("second\0with nul", 15), read_text(file));
  write_text_file_atomic(file, "");
  EXPECT_EQ("", read_text(file));
  EXPECT_EQ(std::vector<std::string>{"notes.txt"}, directory_listing());
}

TEST_F(IoTest, CsvRowsAfterARestartTimeAreDropped) {
  const std::string file = path("timeseries.csv");
  // Logged to t = 0.03, but the checkpoint the run restarts from is at t = 0.02; the last
  // line was torn when the run was killed.
  write_text_file_atomic(file, "time_s,step,ke\n0,0,1\n0.01,10,2\n0.02,20,3\n0.03,30,4\n0.0");
  EXPECT_EQ(2u, trim_csv_rows_after(file, 0.02 + 5e-4));
  EXPECT_EQ("time_s,step,ke\n0,0,1\n0.01,10,2\n0.02,20,3\n", read_text(file));
  EXPECT_EQ(0u, trim_csv_rows_after(file, 1.0));  // nothing later: the file is left as it is
  EXPECT_EQ("time_s,step,ke\n0,0,1\n0.01,10,2\n0.02,20,3\n", read_text(file));
  EXPECT_EQ(0u, trim_csv_rows_after(path("never_written.csv"), 0.0));
  EXPECT_FALSE(fs::exists(path("never_written.csv")));
}

TEST_F(IoTest, CommitFailureNamesBothPaths) {
  const std::string tmp = path(".missing.tmp");
  const std::string final_path = path("final.h5");
  const std::string message = error_message_of([&] { commit_file(tmp, final_path); });
  EXPECT_NE(message.find(tmp), std::string::npos) << message;
  EXPECT_NE(message.find(final_path), std::string::npos) << message;
}

// -----------------------------------------------------------------------------------------------
// XDMF

TEST_F(IoTest, XdmfParticleSeriesDescribesEveryStep) {
  XdmfParticleSeries series(path("particles.xmf"));
  ParticleFrame first = make_particle_frame(17);
  first.time = 0.5;
  series.add("particles_000000.h5", first);
  series.write();
  EXPECT_EQ(1u, count_occurrences(read_text(path("particles.xmf")), "<Time Value="));

  ParticleFrame second = make_particle_frame(0);
  second.time = 1.0;
  series.add("particles_000001.h5", second);
  series.write();
  const std::string xml = read_text(path("particles.xmf"));

  EXPECT_EQ(2u, count_occurrences(xml, "<Time Value="));
  EXPECT_NE(xml.find("<Time Value=\"0.5\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<Xdmf Version=\"3.0\">"), std::string::npos);
  EXPECT_NE(xml.find("CollectionType=\"Temporal\""), std::string::npos);
  EXPECT_NE(xml.find("NumberOfElements=\"17\""), std::string::npos);
  EXPECT_NE(xml.find("Dimensions=\"17 3\">particles_000000.h5:/position<"), std::string::npos);
  EXPECT_NE(xml.find("Dimensions=\"17 6\">particles_000000.h5:/stress<"), std::string::npos);
  EXPECT_NE(xml.find("Dimensions=\"17\">particles_000000.h5:/radius<"), std::string::npos);
  EXPECT_NE(xml.find("NumberOfElements=\"0\""), std::string::npos);
  EXPECT_NE(xml.find("Dimensions=\"0 3\">particles_000001.h5:/position<"), std::string::npos);
  EXPECT_NE(xml.find("NumberType=\"Int\" Precision=\"8\" Dimensions=\"17 2\""), std::string::npos);
  EXPECT_EQ(4u, count_occurrences(xml, "AttributeType=\"Matrix\""));  // stress, cell; 2 steps
  EXPECT_EQ(0u, count_occurrences(xml, "Name=\"position\""));         // geometry, not an attribute
  EXPECT_EQ(std::vector<std::string>{"particles.xmf"}, directory_listing());
}

TEST_F(IoTest, XdmfParticleSeriesNeedsPositions) {
  XdmfParticleSeries series(path("particles.xmf"));
  ParticleFrame frame = make_particle_frame(2);
  frame.reals.erase(frame.reals.begin() + 1);
  EXPECT_THROW(series.add("x.h5", frame), std::runtime_error);
}

TEST_F(IoTest, XdmfGridSeriesUsesZyxOrderAndPointDimensions) {
  XdmfGridSeries series(path("fluid.xmf"));
  GridFrame grid;
  grid.cells = {3, 4, 5};
  grid.origin = {1.0, 2.0, 3.0};
  grid.spacing = {0.5, 0.25, 0.125};
  grid.cell_fields = {RealField{"pressure", 1, std::vector<double>(60)},
                      RealField{"velocity", 3, std::vector<double>(180)}};
  series.add("fluid_0.h5", grid);
  grid.time = 0.1;
  series.add("fluid_1.h5", grid);
  series.write();
  const std::string xml = read_text(path("fluid.xmf"));

  EXPECT_EQ(2u, count_occurrences(xml, "<Time Value="));
  EXPECT_EQ(2u, count_occurrences(xml, "TopologyType=\"3DCoRectMesh\" Dimensions=\"6 5 4\""));
  EXPECT_EQ(2u, count_occurrences(xml, "Dimensions=\"3\">3 2 1</DataItem>"));
  EXPECT_EQ(2u, count_occurrences(xml, "Dimensions=\"3\">0.125 0.25 0.5</DataItem>"));
  EXPECT_NE(xml.find("Dimensions=\"5 4 3\">fluid_1.h5:/pressure<"), std::string::npos);
  EXPECT_NE(xml.find("Dimensions=\"5 4 3 3\">fluid_1.h5:/velocity<"), std::string::npos);
  EXPECT_EQ(4u, count_occurrences(xml, "Center=\"Cell\""));
}

}  // namespace
}  // namespace shoal::io
