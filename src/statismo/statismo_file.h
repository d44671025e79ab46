// Statismo / Scalismo shape-model files (.h5), both ways, through the HDF5 C library (Debian's
// libhdf5). This unit is the only place in ssmkit that calls HDF5. docs/model-format.md
// ("Statismo and Scalismo interop") has the mapping; in short:
//
// ===== the Statismo 0.9 layout, as ssmkit reads and writes it ====================================
// The names, types and ranks follow Statismo's modules/core/include/StatismoIO.h (Save /
// LoadStatisticalModel) and Scalismo's src/main/scala/scalismo/io/StatismoIO.scala
// (writeStatismoPointModel, readStatismoPointModel, readStandardPCAbasis) with
// StatismoDomainIO.scala (datasetType, cells) and HDF5Utils.scala (how each item is typed):
//   /version/majorVersion, /version/minorVersion   int32, scalar (0 and 9 written)
//   /representer                 group; string attributes "name" (written:
//                                "itkStandardMeshRepresenter"), "datasetType" ("POLYGON_MESH" with
//                                triangles, "POINT_SET" without), "version/majorVersion" "0",
//                                "version/minorVersion" "9" (as Scalismo writes them)
//   /representer/points          float32 {3, N}: all x, then all y, then all z
//   /representer/cells           int32 {3, M}: all first corners, then second, then third
//   /model/mean                  float32 {3N}: x0 y0 z0 x1 ...
//   /model/pcaBasis              float32 {3N, k} row-major; U * sqrt(lambda) in 0.8 (divided out
//                                on reading). Written orthonormal. Read: kept bit for bit when
//                                orthonormal (max |B^T B - I| <= 1e-3); otherwise (Scalismo's
//                                low-rank Gaussian-process models store sampled eigenfunctions)
//                                re-expressed as orthonormal modes with the same covariance
//                                B L B^T, noted in the metadata key statismo_basis (refused
//                                instead when /ssmkit is present: ssmkit wrote it orthonormal)
//   /model/pcaVariance           float32 {k}
//   /model/noiseVariance         float32 {1} (a scalar is read too); 0 written
//   /modelinfo/build-time, /modelinfo/modelBuilder-0/{buildTime, builderName}  fixed-length
//                                strings {1}; modelBuilder-0/parameters and dataInfo groups
// Strings are fixed-length, NUL-terminated ASCII/UTF-8 of dataspace {1} when written; scalar and
// variable-length strings are read too.
//
// ===== /ssmkit: what .ssm holds and Statismo has no place for (Scalismo ignores it) =============
//   attribute formatVersion      int32 1
//   totalVariance                float64 scalar     trainingShapeCount  uint32 scalar
//   landmarks/names              fixed strings {L}  landmarks/kinds     uint32 {L} (0 vertex,
//   landmarks/elements           uint32 {L}         1 surface point)
//   landmarks/barycentric        float32 {L, 3}
//   regions/names                fixed strings {R}  regions/counts      uint32 {R}
//   regions/vertices             uint32 {sum of counts}
//   metadata/keys, metadata/values  fixed strings {K}
// Empty lists are left out. With /ssmkit present, .ssm -> .h5 -> .ssm gives the same bytes: every
// array is float32 / uint32 in both formats and total variance stays float64.
// Without it (a file from Statismo or Scalismo): total variance = the sum of pcaVariance (the
// training trace is unknown), training shape count 0, and metadata keys source_format,
// statismo_representer, statismo_build_time, statismo_noise_variance and (when there were any)
// statismo_ignored (top-level groups ssmkit does not read, e.g. Scalismo's /activeShapeModel).
//
// Refused, each by name: other datasetTypes (VOLUME_MESH, LINE_MESH, IMAGE, ...), the legacy
// representers that embed a VTK file (vtkPolyDataRepresenter, itkMeshRepresenter), versions other
// than 0.8, 0.9 and 1.x, missing or mistyped items, wrong ranks or sizes, k mismatches, NaN or
// infinity, negative, zero or increasing variances, cell ids out of range, declared sizes beyond
// the .ssm limits or beyond what the file stores, truncated or non-HDF5 files. The result is then
// validated as an .ssm model (serialize_model: orthonormal modes, landmarks, regions, ...).
//
// Files are read whole through read_whole_file (regular files only) and opened by HDF5 from
// memory (core driver); written as an in-memory HDF5 image and put in place by
// write_file_atomically. HDF5's automatic error printing is turned off: nothing goes to stderr.
// HDF5 (Debian's serial build) is not thread-safe, so calls into this unit are serialized.
// ================================================================================================
#pragma once

#include <string>
#include <string_view>

#include "core/diagnostics.h"
#include "core/status.h"
#include "model/model_file.h"

namespace ssm::statismo {

// Reads an HDF5 image (`bytes`, the file's contents; `name` is used in messages) as a Statismo
// model. On success `contents` passes serialize_model. Errors: kMalformed, kNonFinite,
// kUnsupported (a representer or dataset type ssmkit does not read), kVersionMismatch.
[[nodiscard]] Status read_statismo_bytes(std::string_view bytes, const char* name,
                                         model::ModelContents* contents, Diagnostics& diag);

// read_whole_file + read_statismo_bytes (kIo when the file cannot be read).
[[nodiscard]] Status read_statismo_file(const std::string& path, model::ModelContents* contents,
                                        Diagnostics& diag);

// The HDF5 image of `contents` in the layout above. `contents` is validated first
// (serialize_model), so nothing that an .ssm reader would refuse is written.
[[nodiscard]] Status statismo_bytes(const model::ModelContents& contents, std::string* bytes,
                                    Diagnostics& diag);

// statismo_bytes + write_file_atomically.
[[nodiscard]] Status write_statismo_file(const std::string& path,
                                         const model::ModelContents& contents, Diagnostics& diag);

// True when `path` ends in ".h5" (case-insensitive): the CLI's choice of format.
bool has_statismo_extension(std::string_view path);

}  // namespace ssm::statismo
