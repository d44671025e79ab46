// The malformed-volume corpus (tests/data/malformed-volumes, made by make_corpus.py there): each
// NIfTI-1 and NRRD file gives its status and a message naming the file and the problem, and
// leaves no image behind.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "image/volume_io.h"
#include "mesh/mesh_test_support.h"

namespace ssm {
namespace {

struct Expectation {
  const char* file;
  Status status;
  const char* keyword;
};

const Expectation kCorpus[] = {
    {"short.nii", Status::kMalformed, "shorter than the 348-byte NIfTI-1 header"},
    {"bad_sizeof.nii", Status::kMalformed, "sizeof_hdr is not 348"},
    {"two_file.nii", Status::kUnsupported, "two-file .hdr/.img"},
    {"bad_magic.nii", Status::kMalformed, "magic is not 'n+1'"},
    {"seven_dims.nii", Status::kUnsupported, "dim[0] = 7"},
    {"time_points.nii", Status::kUnsupported, "dim[4] = 3 time points"},
    {"complex.nii", Status::kUnsupported, "datatype 32"},
    {"bitpix_mismatch.nii", Status::kMalformed, "bitpix 8 disagrees with datatype INT16"},
    {"vox_offset_inside_header.nii", Status::kMalformed, "vox_offset 100"},
    {"truncated.nii", Status::kMalformed, "(truncated?)"},
    {"negative_dim.nii", Status::kMalformed, "dim[2] = -3"},
    {"zero_pixdim.nii", Status::kMalformed, "pixdim[2] = 0"},
    {"singular_sform.nii", Status::kMalformed, "sform (srow_x/y/z) is singular"},
    {"nan_value.nii", Status::kNonFinite, "value 1 is nan"},
    {"truncated.nii.gz", Status::kMalformed, "gzip data end early"},
    {"no_magic.nrrd", Status::kMalformed, "not a NRRD file"},
    {"no_type.nrrd", Status::kMalformed, "no 'type'"},
    {"unknown_type.nrrd", Status::kUnsupported, "type 'block'"},
    {"sizes_mismatch.nrrd", Status::kMalformed, "needs one size per dimension"},
    {"no_encoding.nrrd", Status::kMalformed, "no 'encoding'"},
    {"bzip2.nrrd", Status::kUnsupported, "encoding 'bzip2'"},
    {"no_endian.nrrd", Status::kMalformed, "no 'endian' for 2-byte values"},
    {"short_data.nrrd", Status::kMalformed, "the raw data have 20 bytes"},
    {"bad_direction.nrrd", Status::kMalformed, "a direction is not '(x,y[,z])'"},
    {"byte_skip.nrrd", Status::kUnsupported, "byte skip -1"},
    {"list_data_file.nhdr", Status::kUnsupported, "data file 'LIST'"},
    {"missing_data_file.nhdr", Status::kIo, "missing_data_file.raw"},
    {"bad_gzip.nrrd", Status::kMalformed, "corrupt gzip data"},
    {"ascii_count.nrrd", Status::kMalformed, "says 4 values, the ascii data have 3"},
    {"no_blank_line.nrrd", Status::kMalformed, "no blank line ends the header"},
    {"nan_float.nrrd", Status::kNonFinite, "value 1 is inf"},
    {"field_without_colon.nrrd", Status::kMalformed, "expected 'field: value'"},
};

TEST(VolumeMalformed, EveryCorpusFileGivesItsStatusAndMessage) {
  for (const Expectation& e : kCorpus) {
    SCOPED_TRACE(e.file);
    const std::string path =
        test::source_path(std::string("tests/data/malformed-volumes/") + e.file);
    Diagnostics diag;
    Image image;
    image.values.assign(5, 1.0f);
    const Status status = read_volume(path.c_str(), &image, diag);
    EXPECT_EQ(status, e.status) << status_name(status) << ": " << diag.message();
    const std::string message = diag.message();
    EXPECT_NE(message.find(e.file), std::string::npos) << message;
    EXPECT_NE(message.find(e.keyword), std::string::npos)
        << "expected '" << e.keyword << "' in: " << message;
    EXPECT_TRUE(image.values.empty()) << "failed reads leave no image";
  }
}

TEST(VolumeMalformed, EveryFileInTheCorpusIsInTheTable) {
  std::set<std::string> listed;
  for (const Expectation& e : kCorpus) listed.insert(e.file);
  for (const std::string& name :
       test::list_dir(test::source_path("tests/data/malformed-volumes"))) {
    if (name != "make_corpus.py") {
      EXPECT_TRUE(listed.count(name) == 1) << name << " has no expectation in kCorpus";
    }
  }
}

}  // namespace
}  // namespace ssm
