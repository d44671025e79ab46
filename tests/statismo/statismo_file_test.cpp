// Statismo / Scalismo .h5 models: the real Scalismo files against their own datasets (read here
// with the HDF5 API as an independent oracle), the layout Scalismo's reader expects, bit-exact
// .ssm -> .h5 -> .ssm, and a corpus of broken files, each refused by name with nothing on stderr.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "mesh/mesh_test_support.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "model/model_test_support.h"
#include "statismo/statismo_file.h"

namespace {

using ssm::Diagnostics;
using ssm::Status;
using ssm::model::ModelContents;
using ssm::model::ModelView;

const std::string kData = std::string(SSM_SOURCE_DIR) + "/tests/data/scalismo-models/";

std::string scratch() {
  return ssm::test::scratch_dir(std::string("Statismo.") +
                                ::testing::UnitTest::GetInstance()->current_test_info()->name());
}

// ---- The oracle: HDF5 read directly, without the adapter ----------------------------------------

struct H5File {
  hid_t id = -1;
  explicit H5File(const std::string& path, unsigned flags = H5F_ACC_RDONLY)
      : id(H5Fopen(path.c_str(), flags, H5P_DEFAULT)) {}
  ~H5File() {
    if (id >= 0) H5Fclose(id);
  }
};

std::vector<hsize_t> dims_of(hid_t file, const char* path) {
  const hid_t set = H5Dopen2(file, path, H5P_DEFAULT);
  EXPECT_GE(set, 0) << path;
  const hid_t space = H5Dget_space(set);
  std::vector<hsize_t> dims(static_cast<size_t>(std::max(0, H5Sget_simple_extent_ndims(space))));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  H5Sclose(space);
  H5Dclose(set);
  return dims;
}

template <typename T>
std::vector<T> read_dataset(hid_t file, const char* path, hid_t memory_type) {
  const hid_t set = H5Dopen2(file, path, H5P_DEFAULT);
  EXPECT_GE(set, 0) << path;
  const hid_t space = H5Dget_space(set);
  std::vector<T> values(static_cast<size_t>(H5Sget_simple_extent_npoints(space)));
  EXPECT_GE(H5Dread(set, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), 0) << path;
  H5Sclose(space);
  H5Dclose(set);
  return values;
}

ModelView view_of(const ModelContents& contents, std::vector<std::byte>* bytes) {
  Diagnostics diag;
  EXPECT_EQ(ssm::model::serialize_model(contents, bytes, diag), Status::kOk) << diag.message();
  ModelView view;
  EXPECT_EQ(ssm::model::open_model_view(*bytes, &view, diag), Status::kOk) << diag.message();
  return view;
}

// ---- Real Scalismo files ------------------------------------------------------------------------

TEST(Statismo, ScalismoAsmModelGivesTheInstancesOfItsOwnDatasets) {
  const std::string path = kData + "asm-model.h5";
  Diagnostics diag;
  ModelContents contents;
  ASSERT_EQ(ssm::statismo::read_statismo_file(path, &contents, diag), Status::kOk)
      << diag.message();
  std::vector<std::byte> bytes;
  const ModelView view = view_of(contents, &bytes);

  H5File file(path);
  ASSERT_GE(file.id, 0);
  const std::vector<float> mean = read_dataset<float>(file.id, "/model/mean", H5T_NATIVE_FLOAT);
  const std::vector<float> basis =
      read_dataset<float>(file.id, "/model/pcaBasis", H5T_NATIVE_FLOAT);
  const std::vector<float> variance =
      read_dataset<float>(file.id, "/model/pcaVariance", H5T_NATIVE_FLOAT);
  const std::vector<int32_t> cells =
      read_dataset<int32_t>(file.id, "/representer/cells", H5T_NATIVE_INT32);
  const std::vector<hsize_t> basis_dims = dims_of(file.id, "/model/pcaBasis");
  ASSERT_EQ(basis_dims.size(), 2u);
  const size_t dimension = basis_dims[0];
  const size_t k = basis_dims[1];
  ASSERT_EQ(dimension, 4200u);
  ASSERT_EQ(k, 50u);
  ASSERT_EQ(view.point_count, 1400u);
  ASSERT_EQ(view.mode_count, 50u);
  ASSERT_EQ(view.triangle_count(), 2800u);

  // The triangles are the cells, transposed; the model says where it came from.
  for (size_t t = 0; t < 2800; ++t) {
    for (size_t c = 0; c < 3; ++c) {
      ASSERT_EQ(view.triangles[3 * t + c], static_cast<uint32_t>(cells[c * 2800 + t]));
    }
  }
  for (size_t i = 0; i < dimension; ++i) {
    ASSERT_EQ(view.mean[i], mean[i]);
  }
  EXPECT_EQ(view.metadata_value("source_format"), "statismo 0.9");
  EXPECT_EQ(view.metadata_value("statismo_representer"), "itkStandardMeshRepresenter");
  EXPECT_EQ(view.metadata_value("statismo_build_time"), "Wed Jun 03 10:49:56 CEST 2015");
  EXPECT_EQ(view.metadata_value("statismo_ignored"), "");  // the file has no ASM profiles

  // This Scalismo model is a low-rank Gaussian process: its stored basis B is not orthonormal
  // (squared column norms ~1300, overlapping columns), so ssmkit holds the same distribution
  // N(mean, B L B^T) in orthonormal modes U with variances s. The oracle, from the file's own
  // datasets in double: (1) the covariance U s U^T z equals B L B^T z for random z; (2) each file
  // instance mean + B b (b = 0, e_i sqrt(lambda_i), a mixed b) is an ssmkit instance: with
  // b' = U^T (x - mean), model_instance(b') gives x back, and its Mahalanobis distance equals the
  // file model's sqrt(b^T L^-1 b) (1 for e_i sqrt(lambda_i)).
  EXPECT_NE(view.metadata_value("statismo_basis"), "");
  double column_norm = 0;
  for (size_t i = 0; i < dimension; ++i) column_norm += double{basis[i * k]} * basis[i * k];
  EXPECT_GT(std::abs(column_norm - 1), 100.0) << "the file's basis is not orthonormal";
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 3; ++trial) {
    std::vector<double> z(dimension);
    for (double& value : z) value = normal(rng);
    std::vector<double> file_side(dimension, 0.0);
    std::vector<double> ssm_side(dimension, 0.0);
    for (size_t j = 0; j < k; ++j) {
      double bz = 0;
      double uz = 0;
      for (size_t i = 0; i < dimension; ++i) {
        bz += double{basis[i * k + j]} * z[i];
        uz += double{view.modes[j * dimension + i]} * z[i];
      }
      for (size_t i = 0; i < dimension; ++i) {
        file_side[i] += double{basis[i * k + j]} * variance[j] * bz;
        ssm_side[i] += double{view.modes[j * dimension + i]} * view.variances[j] * uz;
      }
    }
    double worst = 0;
    double largest = 0;
    for (size_t i = 0; i < dimension; ++i) {
      worst = std::max(worst, std::abs(file_side[i] - ssm_side[i]));
      largest = std::max(largest, std::abs(file_side[i]));
    }
    EXPECT_LT(worst, 1e-5 * largest) << "covariance differs, trial " << trial;
  }

  std::vector<std::vector<float>> weights;
  weights.push_back(std::vector<float>(k, 0.0f));
  for (size_t i : {size_t{0}, size_t{1}, size_t{7}, size_t{49}}) {
    std::vector<float> b(k, 0.0f);
    b[i] = std::sqrt(variance[i]);
    weights.push_back(b);
  }
  std::vector<float> mixed(k);
  for (size_t j = 0; j < k; ++j) {
    mixed[j] = static_cast<float>((j % 2 == 0 ? 1.5 : -2.0) * std::sqrt(variance[j]));
  }
  weights.push_back(mixed);
  std::vector<float> instance(dimension);
  for (const std::vector<float>& b : weights) {
    std::vector<double> expected(dimension);
    double file_mahalanobis = 0;
    for (size_t j = 0; j < k; ++j) file_mahalanobis += double{b[j]} * b[j] / variance[j];
    for (size_t i = 0; i < dimension; ++i) {
      expected[i] = mean[i];
      for (size_t j = 0; j < k; ++j) expected[i] += double{basis[i * k + j]} * double{b[j]};
    }
    std::vector<float> mapped(k);
    for (size_t j = 0; j < k; ++j) {
      double dot = 0;
      for (size_t i = 0; i < dimension; ++i) {
        dot += double{view.modes[j * dimension + i]} * (expected[i] - mean[i]);
      }
      mapped[j] = static_cast<float>(dot);
    }
    ASSERT_EQ(ssm::model::model_instance(view, mapped, {}, instance, diag), Status::kOk)
        << diag.message();
    double worst = 0;
    for (size_t i = 0; i < dimension; ++i) {
      worst = std::max(worst,
                       std::abs(expected[i] - double{instance[i]}) / (1.0 + std::abs(expected[i])));
    }
    EXPECT_LT(worst, 1e-5);
    EXPECT_NEAR(ssm::model::mahalanobis_distance(view.variances, mapped),
                std::sqrt(file_mahalanobis), 1e-3 * (1 + std::sqrt(file_mahalanobis)));
  }
}

TEST(Statismo, TetrahedralScalismoModelIsRefusedByName) {
  const std::string path = kData + "TetraMeshModel1.h5";
  Diagnostics diag;
  ModelContents contents;
  EXPECT_EQ(ssm::statismo::read_statismo_file(path, &contents, diag), Status::kMalformed);
  const std::string message = diag.message();
  // The shipped copy is damaged (its /representer header lies past the end of the file), so the
  // representer cannot even be opened; that is what the message says. A readable tetrahedral
  // model is refused by its datasetType in the corpus below (VOLUME_MESH).
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("/version"), std::string::npos) << message;
  EXPECT_NE(message.find("damaged or truncated"), std::string::npos) << message;
  EXPECT_EQ(contents.point_count, 0u);
}

// ---- Writing: the layout Scalismo's reader expects, and bit-exact round trips -------------------

void collect(hid_t file, const std::string& group, std::set<std::string>* objects) {
  struct Walk {
    static herr_t visit(hid_t, const char* name, const H5L_info_t*, void* data) {
      static_cast<std::vector<std::string>*>(data)->emplace_back(name);
      return 0;
    }
  };
  std::vector<std::string> names;
  hsize_t index = 0;
  H5Literate_by_name(file, group.c_str(), H5_INDEX_NAME, H5_ITER_INC, &index, Walk::visit, &names,
                     H5P_DEFAULT);
  for (const std::string& name : names) {
    const std::string path = (group == "/" ? "/" : group + "/") + name;
    const hid_t object = H5Oopen(file, path.c_str(), H5P_DEFAULT);
    const bool is_group = H5Iget_type(object) == H5I_GROUP;
    H5Oclose(object);
    objects->insert(path + (is_group ? "/" : ""));
    if (is_group) collect(file, path, objects);
  }
}

struct Expected {
  const char* path;
  H5T_class_t type_class;
  int rank;  // 0 = scalar
};

std::string string_attribute(hid_t file, const char* group, const char* name) {
  const hid_t object = H5Oopen(file, group, H5P_DEFAULT);
  const hid_t attribute = H5Aopen(object, name, H5P_DEFAULT);
  EXPECT_GE(attribute, 0) << group << " @" << name;
  const hid_t type = H5Aget_type(attribute);
  EXPECT_EQ(H5Tget_class(type), H5T_STRING);
  EXPECT_EQ(H5Tis_variable_str(type), 0) << "Scalismo writes fixed-length strings";
  std::string value(H5Tget_size(type), '\0');
  H5Aread(attribute, type, value.data());
  H5Tclose(type);
  H5Aclose(attribute);
  H5Oclose(object);
  return value.c_str();
}

void expect_scalismo_layout(const std::string& path, const ModelContents& contents) {
  H5File file(path);
  ASSERT_GE(file.id, 0) << path;
  // What Scalismo's src/main/scala/scalismo/io/StatismoIO.scala reads (readStatismoPointModel,
  // readStandardMeshRepresentation, readStandardMeanVector, readStandardPCAbasis) and Statismo's
  // StatismoIO.h LoadStatisticalModel adds (/model/noiseVariance), with the types Scalismo's
  // HDF5Utils.scala writes: float32 arrays, int32 cells and version numbers.
  const Expected expected[] = {
      {"/version/majorVersion", H5T_INTEGER, 0},
      {"/version/minorVersion", H5T_INTEGER, 0},
      {"/representer/points", H5T_FLOAT, 2},
      {"/representer/cells", H5T_INTEGER, 2},
      {"/model/mean", H5T_FLOAT, 1},
      {"/model/pcaBasis", H5T_FLOAT, 2},
      {"/model/pcaVariance", H5T_FLOAT, 1},
      {"/model/noiseVariance", H5T_FLOAT, 1},
  };
  for (const Expected& item : expected) {
    const hid_t set = H5Dopen2(file.id, item.path, H5P_DEFAULT);
    ASSERT_GE(set, 0) << item.path;
    const hid_t type = H5Dget_type(set);
    const hid_t space = H5Dget_space(set);
    EXPECT_EQ(H5Tget_class(type), item.type_class) << item.path;
    EXPECT_EQ(H5Tget_size(type), 4u) << item.path;  // float32 / int32
    EXPECT_EQ(H5Sget_simple_extent_ndims(space), item.rank) << item.path;
    H5Sclose(space);
    H5Tclose(type);
    H5Dclose(set);
  }
  EXPECT_EQ(read_dataset<int32_t>(file.id, "/version/majorVersion", H5T_NATIVE_INT32)[0], 0);
  EXPECT_EQ(read_dataset<int32_t>(file.id, "/version/minorVersion", H5T_NATIVE_INT32)[0], 9);
  EXPECT_EQ(string_attribute(file.id, "/representer", "name"), "itkStandardMeshRepresenter");
  EXPECT_EQ(string_attribute(file.id, "/representer", "datasetType"), "POLYGON_MESH");
  const size_t n = contents.point_count;
  const size_t k = contents.mode_count();
  const size_t t = contents.triangles.size() / 3;
  EXPECT_EQ(dims_of(file.id, "/representer/points"), (std::vector<hsize_t>{3, n}));
  EXPECT_EQ(dims_of(file.id, "/representer/cells"), (std::vector<hsize_t>{3, t}));
  EXPECT_EQ(dims_of(file.id, "/model/mean"), (std::vector<hsize_t>{3 * n}));
  EXPECT_EQ(dims_of(file.id, "/model/pcaBasis"), (std::vector<hsize_t>{3 * n, k}));
  EXPECT_EQ(dims_of(file.id, "/model/pcaVariance"), (std::vector<hsize_t>{k}));

  // Exactly these objects: Statismo's groups, its model info, and /ssmkit.
  std::set<std::string> objects;
  collect(file.id, "/", &objects);
  std::set<std::string> statismo;
  std::set<std::string> extra;
  for (const std::string& object : objects) {
    const bool in_extra = (object.rfind("/ssmkit/", 0) == 0 && object != "/ssmkit/") ||
                          (object.rfind("/modelinfo/modelBuilder-0/parameters/", 0) == 0 &&
                           object != "/modelinfo/modelBuilder-0/parameters/");
    (in_extra ? extra : statismo).insert(object);
  }
  const std::set<std::string> expected_statismo = {"/version/",
                                                   "/version/majorVersion",
                                                   "/version/minorVersion",
                                                   "/representer/",
                                                   "/representer/points",
                                                   "/representer/cells",
                                                   "/model/",
                                                   "/model/mean",
                                                   "/model/noiseVariance",
                                                   "/model/pcaBasis",
                                                   "/model/pcaVariance",
                                                   "/modelinfo/",
                                                   "/modelinfo/build-time",
                                                   "/modelinfo/modelBuilder-0/",
                                                   "/modelinfo/modelBuilder-0/buildTime",
                                                   "/modelinfo/modelBuilder-0/builderName",
                                                   "/modelinfo/modelBuilder-0/dataInfo/",
                                                   "/modelinfo/modelBuilder-0/parameters/",
                                                   "/ssmkit/"};
  EXPECT_EQ(statismo, expected_statismo);
  std::set<std::string> expected_extra = {"/ssmkit/totalVariance", "/ssmkit/trainingShapeCount"};
  if (!contents.landmarks.empty()) {
    expected_extra.insert({"/ssmkit/landmarks/", "/ssmkit/landmarks/names",
                           "/ssmkit/landmarks/kinds", "/ssmkit/landmarks/elements",
                           "/ssmkit/landmarks/barycentric"});
  }
  if (!contents.regions.empty()) {
    expected_extra.insert({"/ssmkit/regions/", "/ssmkit/regions/names", "/ssmkit/regions/counts",
                           "/ssmkit/regions/vertices"});
  }
  if (!contents.metadata.empty()) {
    expected_extra.insert(
        {"/ssmkit/metadata/", "/ssmkit/metadata/keys", "/ssmkit/metadata/values"});
  }
  for (const auto& [key, value] : contents.metadata) {
    if (key.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") ==
        std::string::npos) {
      expected_extra.insert("/modelinfo/modelBuilder-0/parameters/" + key);
    }
  }
  EXPECT_EQ(extra, expected_extra);
}

void expect_bit_exact_round_trip(const std::vector<std::byte>& original, const std::string& dir) {
  Diagnostics diag;
  ModelView view;
  ASSERT_EQ(ssm::model::open_model_view(original, &view, diag), Status::kOk) << diag.message();
  const ModelContents contents = ssm::model::contents_from_view(view);
  std::vector<std::byte> again;
  ASSERT_EQ(ssm::model::serialize_model(contents, &again, diag), Status::kOk);
  ASSERT_EQ(again, original) << "precondition: the .ssm writer reproduces the file";

  const std::string h5 = dir + "/model.h5";
  ASSERT_EQ(ssm::statismo::write_statismo_file(h5, contents, diag), Status::kOk) << diag.message();
  expect_scalismo_layout(h5, contents);
  ModelContents back;
  ASSERT_EQ(ssm::statismo::read_statismo_file(h5, &back, diag), Status::kOk) << diag.message();
  std::vector<std::byte> round_trip;
  ASSERT_EQ(ssm::model::serialize_model(back, &round_trip, diag), Status::kOk);
  EXPECT_EQ(round_trip, original) << "the .ssm -> .h5 -> .ssm bytes differ";
  EXPECT_EQ(back.landmarks.size(), contents.landmarks.size());
  EXPECT_EQ(back.regions.size(), contents.regions.size());
}

TEST(Statismo, DefaultModelWrittenAsH5HasScalismosLayoutAndReadsBackBitForBit) {
  Diagnostics diag;
  std::vector<std::byte> original;
  ASSERT_EQ(
      ssm::model::read_file_bytes(
          std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm", &original, diag),
      Status::kOk)
      << diag.message();
  expect_bit_exact_round_trip(original, scratch());
}

TEST(Statismo, SmallModelWithLandmarksRegionsAndMetadataReadsBackBitForBit) {
  ModelContents contents = ssm::model::testing::small_model(9, 4, 17);
  contents.metadata.push_back({"inputs", "a.ply\nb.ply\nc.ply"});
  contents.metadata.push_back({"note with spaces/and slash", "\xc3\xa9t\xc3\xa9 UTF-8"});
  std::vector<std::byte> original;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::serialize_model(contents, &original, diag), Status::kOk);
  ASSERT_FALSE(contents.landmarks.empty());
  ASSERT_FALSE(contents.regions.empty());
  expect_bit_exact_round_trip(original, scratch());
}

TEST(Statismo, PointModelIsWrittenAsAPointSet) {
  ModelContents contents = ssm::model::testing::small_model(5, 2, 3);
  contents.triangles.clear();
  contents.landmarks.erase(contents.landmarks.begin() + 1, contents.landmarks.end());
  const std::string path = scratch() + "/points.h5";
  Diagnostics diag;
  ASSERT_EQ(ssm::statismo::write_statismo_file(path, contents, diag), Status::kOk)
      << diag.message();
  {
    H5File file(path);
    EXPECT_EQ(string_attribute(file.id, "/representer", "datasetType"), "POINT_SET");
    EXPECT_LE(H5Lexists(file.id, "/representer/cells", H5P_DEFAULT), 0);
  }
  ModelContents back;
  ASSERT_EQ(ssm::statismo::read_statismo_file(path, &back, diag), Status::kOk) << diag.message();
  EXPECT_TRUE(back.triangles.empty());
  EXPECT_EQ(back.mean, contents.mean);
  EXPECT_EQ(back.modes, contents.modes);
}

// ---- Files mutated with the HDF5 API ------------------------------------------------------------

// A valid small model as an .h5 file in `dir`, optionally without the /ssmkit group (as a file
// from Scalismo would be).
std::string base_file(const std::string& dir, const char* name, bool with_ssmkit = true) {
  const ModelContents contents = ssm::model::testing::small_model(6, 3, 11);
  const std::string path = dir + "/" + name;
  Diagnostics diag;
  EXPECT_EQ(ssm::statismo::write_statismo_file(path, contents, diag), Status::kOk)
      << diag.message();
  if (!with_ssmkit) {
    H5File file(path, H5F_ACC_RDWR);
    EXPECT_GE(H5Ldelete(file.id, "/ssmkit", H5P_DEFAULT), 0);
  }
  return path;
}

void replace(hid_t file, const char* path, hid_t type, hid_t memory_type, std::vector<hsize_t> dims,
             const void* data) {
  if (H5Lexists(file, path, H5P_DEFAULT) > 0) H5Ldelete(file, path, H5P_DEFAULT);
  const hid_t space = dims.empty()
                          ? H5Screate(H5S_SCALAR)
                          : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t set = H5Dcreate2(file, path, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(set, 0) << path;
  if (data != nullptr) H5Dwrite(set, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(set);
  H5Sclose(space);
}

void replace_floats(hid_t file, const char* path, std::vector<hsize_t> dims,
                    const std::vector<float>& data) {
  replace(file, path, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, std::move(dims), data.data());
}

void replace_ints(hid_t file, const char* path, std::vector<hsize_t> dims,
                  const std::vector<int32_t>& data) {
  replace(file, path, H5T_STD_I32LE, H5T_NATIVE_INT32, std::move(dims), data.data());
}

// A chunked dataset declaring `dims` whose chunks are never written (nothing stored).
void replace_unstored(hid_t file, const char* path, std::vector<hsize_t> dims) {
  if (H5Lexists(file, path, H5P_DEFAULT) > 0) H5Ldelete(file, path, H5P_DEFAULT);
  const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
  std::vector<hsize_t> chunk(dims.size(), 1);
  chunk.back() = 1024;
  H5Pset_chunk(plist, static_cast<int>(chunk.size()), chunk.data());
  const hid_t set = H5Dcreate2(file, path, H5T_IEEE_F32LE, space, H5P_DEFAULT, plist, H5P_DEFAULT);
  ASSERT_GE(set, 0) << path;
  H5Dclose(set);
  H5Pclose(plist);
  H5Sclose(space);
}

void set_string_attribute(hid_t file, const char* group, const char* name,
                          const std::string& value) {
  const hid_t object = H5Oopen(file, group, H5P_DEFAULT);
  if (H5Aexists(object, name) > 0) H5Adelete(object, name);
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 1);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attribute = H5Acreate2(object, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(attribute, type, value.c_str());
  H5Aclose(attribute);
  H5Sclose(space);
  H5Tclose(type);
  H5Oclose(object);
}

std::vector<float> floats_of(hid_t file, const char* path) {
  return read_dataset<float>(file, path, H5T_NATIVE_FLOAT);
}

struct BrokenCase {
  const char* name;
  std::function<void(hid_t)> mutate;
  Status status;
  std::vector<std::string> words;
  bool with_ssmkit = true;  // false: as a file from Scalismo, without the /ssmkit group
};

// Reads `path` with stderr captured: HDF5 must print nothing.
Status read_silently(const std::string& path, const std::string& dir, Diagnostics& diag,
                     std::string* stderr_text) {
  const std::string capture = dir + "/stderr.txt";
  std::fflush(stderr);
  const int saved = dup(2);
  FILE* sink = std::fopen(capture.c_str(), "w");
  dup2(fileno(sink), 2);
  ModelContents contents;
  const Status status = ssm::statismo::read_statismo_file(path, &contents, diag);
  std::fflush(stderr);
  dup2(saved, 2);
  close(saved);
  std::fclose(sink);
  *stderr_text = ssm::test::read_bytes(capture);
  return status;
}

TEST(Statismo, MalformedCorpusIsRefusedByNameWithNothingOnStderr) {
  const std::string dir = scratch();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<BrokenCase> cases = {
      {"missing_mean",
       [](hid_t f) { H5Ldelete(f, "/model/mean", H5P_DEFAULT); },
       Status::kMalformed,
       {"/model/mean is missing"}},
      {"missing_version",
       [](hid_t f) { H5Ldelete(f, "/version", H5P_DEFAULT); },
       Status::kMalformed,
       {"/version/majorVersion is missing"}},
      {"missing_basis",
       [](hid_t f) { H5Ldelete(f, "/model/pcaBasis", H5P_DEFAULT); },
       Status::kMalformed,
       {"/model/pcaBasis is missing"}},
      {"missing_dataset_type",
       [](hid_t f) {
         const hid_t g = H5Gopen2(f, "/representer", H5P_DEFAULT);
         H5Adelete(g, "datasetType");
         H5Gclose(g);
       },
       Status::kMalformed,
       {"attribute 'datasetType' is missing"}},
      {"basis_rank_1",
       [](hid_t f) { replace_floats(f, "/model/pcaBasis", {54}, std::vector<float>(54)); },
       Status::kMalformed,
       {"/model/pcaBasis is {54}"}},
      {"basis_rank_3",
       [](hid_t f) {
         replace_floats(f, "/model/pcaBasis", {18, 3, 1}, std::vector<float>(54));
       },
       Status::kMalformed,
       {"/model/pcaBasis has rank 3"}},
      {"points_4_rows",
       [](hid_t f) {
         replace_floats(f, "/representer/points", {4, 6}, std::vector<float>(24));
       },
       Status::kMalformed,
       {"/representer/points is {4, 6}"}},
      {"mean_too_short",
       [](hid_t f) { replace_floats(f, "/model/mean", {15}, std::vector<float>(15)); },
       Status::kMalformed,
       {"/model/mean has 15 values, expected 3N = 18"}},
      {"k_mismatch",
       [](hid_t f) {
         replace_floats(f, "/model/pcaVariance", {2}, {16.0f, 4.0f});
       },
       Status::kMalformed,
       {"/model/pcaBasis is {18, 3}", "{18, 2}"}},
      {"nan_in_mean",
       [nan](hid_t f) {
         std::vector<float> mean = floats_of(f, "/model/mean");
         mean[4] = nan;
         replace_floats(f, "/model/mean", {18}, mean);
       },
       Status::kNonFinite,
       {"/model/mean[4]", "not finite"}},
      {"inf_in_basis",
       [](hid_t f) {
         std::vector<float> basis = floats_of(f, "/model/pcaBasis");
         basis[7] = std::numeric_limits<float>::infinity();
         replace_floats(f, "/model/pcaBasis", {18, 3}, basis);
       },
       Status::kNonFinite,
       {"/model/pcaBasis[7]"}},
      {"negative_variance",
       [](hid_t f) {
         replace_floats(f, "/model/pcaVariance", {3}, {16.0f, -1.0f, -2.0f});
       },
       Status::kMalformed,
       {"/model/pcaVariance[1] = -1"}},
      {"zero_variance",
       [](hid_t f) {
         replace_floats(f, "/model/pcaVariance", {3}, {16.0f, 4.0f, 0.0f});
       },
       Status::kMalformed,
       {"/model/pcaVariance[2] = 0", "positive"}},
      {"increasing_variance",
       [](hid_t f) {
         replace_floats(f, "/model/pcaVariance", {3}, {1.0f, 2.0f, 3.0f});
       },
       Status::kMalformed,
       {"increases at mode 1"}},
      {"negative_noise",
       [](hid_t f) { replace_floats(f, "/model/noiseVariance", {1}, {-0.5f}); },
       Status::kMalformed,
       {"/model/noiseVariance = -0.5 is negative"}},
      {"cells_out_of_range",
       [](hid_t f) {
         replace_ints(f, "/representer/cells", {3, 4}, {0, 1, 2, 3, 1, 2, 3, 4, 2, 3, 4, 6});
       },
       Status::kMalformed,
       {"triangle 3 corner 2 is point 6, outside 0..5"}},
      {"cells_negative",
       [](hid_t f) {
         replace_ints(f, "/representer/cells", {3, 4}, {0, -1, 2, 3, 1, 2, 3, 4, 2, 3, 4, 5});
       },
       Status::kMalformed,
       {"triangle 1 corner 0 is point -1"}},
      {"cells_tetrahedra_in_polygon_mesh",
       [](hid_t f) {
         replace_ints(f, "/representer/cells", {4, 1}, {0, 1, 2, 3});
       },
       Status::kMalformed,
       {"/representer/cells is {4, 1}", "triangles"}},
      {"cells_as_floats",
       [](hid_t f) {
         replace_floats(f, "/representer/cells", {3, 1}, {0.0f, 1.0f, 2.0f});
       },
       Status::kMalformed,
       {"/representer/cells is of floating-point type, expected integer"}},
      {"mean_as_integers",
       [](hid_t f) { replace_ints(f, "/model/mean", {18}, std::vector<int32_t>(18)); },
       Status::kMalformed,
       {"/model/mean is of integer type, expected floating-point"}},
      {"huge_declared_mean_without_data",
       [](hid_t f) { replace_unstored(f, "/model/mean", {hsize_t{1} << 30}); },
       Status::kMalformed,
       {"/model/mean declares 4294967296 bytes of data but stores none"}},
      {"absurd_dimension",
       [](hid_t f) {
         replace_unstored(f, "/model/pcaBasis", {18, hsize_t{1} << 41});
       },
       Status::kMalformed,
       {"/model/pcaBasis declares dimension 1 of 2199023255552: absurd"}},
      {"huge_point_count",
       [](hid_t f) {
         replace_unstored(f, "/representer/points", {3, hsize_t{1} << 27});
       },
       Status::kMalformed,
       {"/representer/points declares", "stores none"}},
      {"version_2_0",
       [](hid_t f) {
         const int32_t two = 2;
         const int32_t zero = 0;
         replace(f, "/version/majorVersion", H5T_STD_I32LE, H5T_NATIVE_INT32, {}, &two);
         replace(f, "/version/minorVersion", H5T_STD_I32LE, H5T_NATIVE_INT32, {}, &zero);
       },
       Status::kVersionMismatch,
       {"Statismo version 2.0"}},
      {"volume_mesh",
       [](hid_t f) {
         set_string_attribute(f, "/representer", "datasetType", "VOLUME_MESH");
         replace_ints(f, "/representer/cells", {4, 1}, {0, 1, 2, 3});
       },
       Status::kUnsupported,
       {"datasetType 'VOLUME_MESH'", "itkStandardMeshRepresenter"}},
      {"line_mesh",
       [](hid_t f) { set_string_attribute(f, "/representer", "datasetType", "LINE_MESH"); },
       Status::kUnsupported,
       {"datasetType 'LINE_MESH'"}},
      {"legacy_vtk_representer",
       [](hid_t f) { set_string_attribute(f, "/representer", "name", "vtkPolyDataRepresenter"); },
       Status::kUnsupported,
       {"'vtkPolyDataRepresenter'", "embedded VTK file"}},
      {"dataset_type_not_a_string",
       [](hid_t f) {
         const hid_t g = H5Gopen2(f, "/representer", H5P_DEFAULT);
         H5Adelete(g, "datasetType");
         const hid_t space = H5Screate(H5S_SCALAR);
         const hid_t a =
             H5Acreate2(g, "datasetType", H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT);
         const int32_t value = 3;
         H5Awrite(a, H5T_NATIVE_INT32, &value);
         H5Aclose(a);
         H5Sclose(space);
         H5Gclose(g);
       },
       Status::kMalformed,
       {"attribute 'datasetType' is of integer type, expected a string"}},
      {"basis_columns_linearly_dependent",
       [](hid_t f) {
         std::vector<float> basis = floats_of(f, "/model/pcaBasis");
         for (size_t i = 0; i < 18; ++i) basis[i * 3 + 2] = basis[i * 3 + 1];
         replace_floats(f, "/model/pcaBasis", {18, 3}, basis);
       },
       Status::kMalformed,
       {"/model/pcaBasis is not orthonormal", "linearly dependent"},
       false},
      {"ssmkit_file_with_a_basis_that_is_not_orthonormal",
       [](hid_t f) {
         std::vector<float> basis = floats_of(f, "/model/pcaBasis");
         for (float& value : basis) value *= 2;
         replace_floats(f, "/model/pcaBasis", {18, 3}, basis);
       },
       Status::kMalformed,
       {"/model/pcaBasis is not orthonormal", "/ssmkit group"}},
      {"ssmkit_format_2",
       [](hid_t f) {
         const hid_t g = H5Gopen2(f, "/ssmkit", H5P_DEFAULT);
         const hid_t a = H5Aopen(g, "formatVersion", H5P_DEFAULT);
         const int32_t two = 2;
         H5Awrite(a, H5T_NATIVE_INT32, &two);
         H5Aclose(a);
         H5Gclose(g);
       },
       Status::kVersionMismatch,
       {"/ssmkit formatVersion is 2"}},
      {"ssmkit_landmark_kind_7",
       [](hid_t f) {
         const std::vector<uint32_t> kinds = {7, 1};
         replace(f, "/ssmkit/landmarks/kinds", H5T_STD_U32LE, H5T_NATIVE_UINT32, {2}, kinds.data());
       },
       Status::kMalformed,
       {"/ssmkit/landmarks/kinds[0] = 7"}},
      {"ssmkit_region_counts_beyond_vertices",
       [](hid_t f) {
         const std::vector<uint32_t> counts = {2, 5};
         replace(f, "/ssmkit/regions/counts", H5T_STD_U32LE, H5T_NATIVE_UINT32, {2}, counts.data());
       },
       Status::kMalformed,
       {"/ssmkit/regions/vertices has 3 entries, expected 7"}},
      {"ssmkit_landmark_vertex_out_of_range",
       [](hid_t f) {
         const std::vector<uint32_t> elements = {6, 0};
         replace(f, "/ssmkit/landmarks/elements", H5T_STD_U32LE, H5T_NATIVE_UINT32, {2},
                 elements.data());
       },
       Status::kMalformed,
       {"not a valid shape model"}},
  };

  for (const BrokenCase& broken : cases) {
    SCOPED_TRACE(broken.name);
    const std::string path =
        base_file(dir, (std::string(broken.name) + ".h5").c_str(), broken.with_ssmkit);
    {
      H5File file(path, H5F_ACC_RDWR);
      ASSERT_GE(file.id, 0);
      broken.mutate(file.id);
    }
    Diagnostics diag;
    std::string err;
    EXPECT_EQ(read_silently(path, dir, diag, &err), broken.status) << diag.message();
    const std::string message = diag.message();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    for (const std::string& word : broken.words) {
      EXPECT_NE(message.find(word), std::string::npos) << "'" << word << "' in: " << message;
    }
    EXPECT_EQ(err, "") << "HDF5 printed to stderr";
  }
}

TEST(Statismo, TruncatedEmptyAndNonHdf5FilesAreRefusedByName) {
  const std::string dir = scratch();
  const std::string good = ssm::test::read_bytes(base_file(dir, "good.h5"));
  ASSERT_GT(good.size(), 2000u);
  struct Raw {
    const char* name;
    std::string bytes;
    std::string words;
  };
  const std::vector<Raw> files = {
      {"empty.h5", "", "not an HDF5 file"},
      {"text.h5", "this is a mesh, honest\n", "not an HDF5 file"},
      {"ssm_renamed.h5", std::string("\x89SSM\r\n\x1a\n", 8) + std::string(200, '\0'),
       "not an HDF5 file"},
      {"signature_only.h5", good.substr(0, 8), "HDF5 cannot open it"},
      {"superblock_only.h5", good.substr(0, 96), "truncated or damaged"},
      {"half.h5", good.substr(0, good.size() / 2), "truncated or damaged"},
      {"all_but_one_byte.h5", good.substr(0, good.size() - 1), "truncated or damaged"},
  };
  for (const Raw& raw : files) {
    SCOPED_TRACE(raw.name);
    const std::string path = dir + "/" + raw.name;
    ssm::test::write_bytes(path, raw.bytes);
    Diagnostics diag;
    std::string err;
    EXPECT_EQ(read_silently(path, dir, diag, &err), Status::kMalformed) << diag.message();
    const std::string message = diag.message();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(raw.words), std::string::npos) << message;
    EXPECT_EQ(err, "");
  }
  // Every truncation point, coarsely: never accepted, never printed.
  for (size_t cut = 0; cut < good.size(); cut += 97) {
    const std::string path = dir + "/cut.h5";
    ssm::test::write_bytes(path, good.substr(0, cut));
    Diagnostics diag;
    std::string err;
    EXPECT_NE(read_silently(path, dir, diag, &err), Status::kOk) << cut;
    EXPECT_EQ(err, "") << cut;
  }
  Diagnostics diag;
  ModelContents contents;
  EXPECT_EQ(ssm::statismo::read_statismo_file(dir + "/missing.h5", &contents, diag), Status::kIo);
  EXPECT_NE(std::string(diag.message()).find("missing.h5"), std::string::npos);
}

TEST(Statismo, Version08BasisIsDividedBySqrtVariance) {
  const std::string dir = scratch();
  const std::string path = base_file(dir, "v08.h5", false);
  std::vector<float> orthonormal;
  std::vector<float> variance;
  {
    H5File file(path, H5F_ACC_RDWR);
    orthonormal = floats_of(file.id, "/model/pcaBasis");
    variance = floats_of(file.id, "/model/pcaVariance");
    std::vector<float> scaled = orthonormal;
    for (size_t i = 0; i < 18; ++i) {
      for (size_t k = 0; k < 3; ++k) scaled[i * 3 + k] *= std::sqrt(variance[k]);
    }
    replace_floats(file.id, "/model/pcaBasis", {18, 3}, scaled);
    const int32_t eight = 8;
    replace(file.id, "/version/minorVersion", H5T_STD_I32LE, H5T_NATIVE_INT32, {}, &eight);
  }
  Diagnostics diag;
  ModelContents contents;
  ASSERT_EQ(ssm::statismo::read_statismo_file(path, &contents, diag), Status::kOk)
      << diag.message();
  for (size_t i = 0; i < 18; ++i) {
    for (size_t k = 0; k < 3; ++k) {
      EXPECT_NEAR(contents.modes[k * 18 + i], orthonormal[i * 3 + k], 2e-7);
    }
  }
  EXPECT_EQ(contents.variances, variance);
}

TEST(Statismo, ForeignGroupsSuchAsAsmProfilesAreIgnoredAndNoted) {
  const std::string dir = scratch();
  const std::string path = base_file(dir, "asm.h5", false);
  {
    H5File file(path, H5F_ACC_RDWR);
    const hid_t asm_group =
        H5Gcreate2(file.id, "/activeShapeModel", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Gclose(H5Gcreate2(asm_group, "profiles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    H5Gclose(asm_group);
    replace_floats(file.id, "/activeShapeModel/profiles/means", {2, 3}, std::vector<float>(6));
    H5Gclose(H5Gcreate2(file.id, "/catalog", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  }
  Diagnostics diag;
  ModelContents contents;
  ASSERT_EQ(ssm::statismo::read_statismo_file(path, &contents, diag), Status::kOk)
      << diag.message();
  std::vector<std::byte> bytes;
  const ModelView view = view_of(contents, &bytes);
  EXPECT_EQ(view.metadata_value("statismo_ignored"), "/activeShapeModel /catalog");
  EXPECT_EQ(view.metadata_value("source_format"), "statismo 0.9");
  EXPECT_TRUE(contents.landmarks.empty());  // without /ssmkit there are none
  EXPECT_EQ(contents.training_shape_count, 0u);
  double sum = 0;
  for (float v : contents.variances) sum += v;
  EXPECT_EQ(contents.total_variance, sum);
}

TEST(Statismo, ExtensionChoosesTheFormat) {
  EXPECT_TRUE(ssm::statismo::has_statismo_extension("a/b/model.h5"));
  EXPECT_TRUE(ssm::statismo::has_statismo_extension("MODEL.H5"));
  EXPECT_FALSE(ssm::statismo::has_statismo_extension("model.ssm"));
  EXPECT_FALSE(ssm::statismo::has_statismo_extension("model.hdf5"));
  EXPECT_FALSE(ssm::statismo::has_statismo_extension("h5"));
}

}  // namespace
