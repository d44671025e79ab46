// Volume files beyond MetaImage and Inrimage: NIfTI-1 and NRRD readers, NRRD / NIfTI-1 /
// MetaImage writers, and one entry that picks the reader by the file's name.
//
// World coordinates. An `Image` places pixel (i, j, k) at origin + sum_a index_a * spacing[a] *
// axis[a] in millimetres in the LPS frame (x to the patient's left, y to posterior, z to
// superior), the frame of MetaImage, DICOM and ITK. NIfTI stores RAS (x right, y anterior): the
// reader negates the x and y rows of its transform and the writer negates them back, so one
// physical point has the same Image coordinates whichever file it came from. NRRD's "space"
// says its frame: left-posterior-superior is kept, right-anterior-superior and
// left-anterior-superior are turned into LPS, and any other space (scanner-xyz,
// 3D-right-handed, ...) or none is taken as it is.
//
// NIfTI-1 read (.nii, .nii.gz; gzip is recognised by its magic bytes, whatever the name): the
// 348-byte header in either byte order (sizeof_hdr 348, byte-swapped means big-endian), magic
// "n+1" (the data at vox_offset in the same file; the two-file "ni1" .hdr/.img pair is refused
// by name), dim[0] 2..5 with dim[4] == 1 (one time point) and dim[5] the channels, datatypes
// UINT8 (2), INT16 (4), INT32 (8), FLOAT32 (16), FLOAT64 (64), INT8 (256), UINT16 (512),
// UINT32 (768); scl_slope / scl_inter applied when scl_slope is neither 0 nor (1, 0); the
// transform from sform when sform_code > 0, else from the quaternion when qform_code > 0 (qfac
// from pixdim[0]), else pixdim on the axes (NIfTI's "method 1"); xyzt_units metre / micron
// scaled to millimetres (unknown units are taken as millimetres). Refused by name: a short or
// truncated file, a bad sizeof_hdr or magic, dimensions out of range, more than one time point,
// other datatypes (complex, RGB, ...), a bitpix that disagrees with the datatype, a vox_offset
// inside the header or past the data, a non-finite or zero spacing, a singular transform,
// non-finite values (unless allowed).
//
// NRRD read (.nrrd attached, .nhdr detached): magic NRRD0001..NRRD0005, "field: value" lines,
// "key:=value" pairs and '#' comments (ignored), the header ending at a blank line (attached
// data follows) or at the end of the file (detached, "data file" names a file next to the
// header). Fields: type (every C and stdint spelling of int8 .. uint32, float, double),
// dimension 2..4 (4: the first axis is the channels and has "none" as its space direction or a
// non-spatial kind), sizes, spacings, space / space dimension, space directions, space origin,
// encoding raw / gzip / gz / ascii / text / txt, endian little / big, line skip and byte skip
// 0, data file; descriptive fields (kinds, centers, units, labels, content, min, max, ...)
// ignored. Refused by name: a missing magic or required field, unknown type / encoding /
// endian, sizes that disagree with the dimension, a non-zero skip, a "LIST" or pattern data
// file, data of the wrong size, non-finite values (unless allowed).
//
// Writers (3-D images, any channel count): NRRD (attached, raw or gzip), NIfTI-1 (.nii, or
// gzip when the name ends in .gz; sform and qform both set, qform only when the axes are
// orthonormal) and MetaImage (.mha, LOCAL data, optionally zlib). The element type is chosen:
// uint8 / int16 / uint16 for label maps and CT numbers, float32 for everything else; values
// are rounded to integers for integer types and a value outside the type's range or
// non-finite is refused naming the voxel. Every write is atomic (temporary file + rename).
//
// Modelling code: uses the heap.
#pragma once

#include <string>
#include <string_view>

#include "core/diagnostics.h"
#include "core/status.h"
#include "image/image.h"

namespace ssm {

Status read_nifti(const char* path, Image* out, Diagnostics& diag,
                  const ImageReadOptions& options = {});
// The same on the bytes of a file (gzip or not); `name` starts the messages.
Status parse_nifti(std::string_view bytes, const char* name, Image* out, Diagnostics& diag,
                   const ImageReadOptions& options = {});

Status read_nrrd(const char* path, Image* out, Diagnostics& diag,
                 const ImageReadOptions& options = {});
// The same on bytes; a detached data file is looked up in `directory` (empty: refused, as the
// fuzz target has no file system to offer).
Status parse_nrrd(std::string_view bytes, const char* name, const std::string& directory,
                  Image* out, Diagnostics& diag, const ImageReadOptions& options = {});

// By the name's ending: .nii / .nii.gz, .nrrd / .nhdr, .mha / .mhd, .inr / .inr.gz (gzip
// inflated first). kUnsupported naming the ending otherwise.
Status read_volume(const char* path, Image* out, Diagnostics& diag,
                   const ImageReadOptions& options = {});

// Inflates a gzip member (RFC 1952) of at most `max_bytes` bytes into `out`. kMalformed naming
// `name` when the stream is corrupt or truncated, kUnsupported when it would exceed max_bytes.
Status gunzip(std::string_view compressed, const char* name, size_t max_bytes, std::string* out,
              Diagnostics& diag);
// Deflates `bytes` into a gzip member (zlib's default level).
Status gzip_bytes(std::string_view bytes, std::string* out, Diagnostics& diag);
bool is_gzip(std::string_view bytes);

struct VolumeWriteOptions {
  PixelType type = PixelType::kFloat32;  // kUInt8, kInt16, kUInt16 or kFloat32
  bool compress = false;                 // NRRD gzip, MetaImage zlib (NIfTI: by the name)
};

Status write_nrrd(const char* path, const Image& image, Diagnostics& diag,
                  const VolumeWriteOptions& options = {});
Status write_nifti(const char* path, const Image& image, Diagnostics& diag,
                   const VolumeWriteOptions& options = {});
Status write_metaimage(const char* path, const Image& image, Diagnostics& diag,
                       const VolumeWriteOptions& options = {});
// By the name's ending (.nrrd, .nii, .nii.gz, .mha).
Status write_volume(const char* path, const Image& image, Diagnostics& diag,
                    const VolumeWriteOptions& options = {});

}  // namespace ssm
